"""Solvers behind ``capsule.simulate``: exact stick-slip and the paper's smoothed ODE."""
