"""Experiments on top of :mod:`ridecharge`: Monte Carlo sweeps, the paper's table and figures.

This package is the third layer of the toolkit (``gnep`` → ``ridecharge`` →
``analysis``). It is the only layer, besides the ``ridecharge`` command line,
that writes files.
"""
