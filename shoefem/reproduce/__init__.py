"""The reproduction of the study: the pipeline, its checks, tables and figures
(docs/theory.md).
"""
