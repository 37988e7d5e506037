"""UFL weak forms of fem-tfm: one module per balance law and per wall model.

Pure functions from fields, test functions, closures and measures to UFL forms. This package
imports only ``ufl``; closures (callables or expressions) are handed in by the caller.
"""
