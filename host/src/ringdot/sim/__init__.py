"""Simulation: PER maps, scene rendering, Monte Carlo studies."""
