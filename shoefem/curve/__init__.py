"""The force-deflection curve of a lining and the preloaded roller pair built on it:
the one type the dynamics half takes from the FE half (docs/car.md).
"""
