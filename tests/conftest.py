import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:  # the editable install provides fem_tfm and forms; keep a plain checkout working
    sys.path.insert(0, ROOT)

import fem_tfm  # noqa: E402,F401  (the PETSc wheel's dolfinx_solver must load before any dolfinx import)
