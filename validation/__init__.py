"""Validation scripts: verification cases, the seed paper's study and a performance table.

Run ``python validation/run_all.py [--quick] [--out validation]``; see ``validation/README.md``.
"""
