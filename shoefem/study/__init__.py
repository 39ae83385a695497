"""Studies: the resumable runner and store, the FE and ride cases, their output and
lookup tables, and the design optimisation (docs/optimize.md).
"""
