"""The dynamics half: the 8-DOF car, rail excitation, Newmark, ride metrics, the
ride run, active guides and their sweeps (docs/car.md). Imports nothing of the
FE half (tests/test_layout.py).
"""
