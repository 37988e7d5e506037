"""Output of a fem_tfm run (one module each): ParaView field series, the run summary and restart checkpoints.

* :class:`FieldWriter` writes a time series of named dolfinx Functions for ParaView, one dataset
  per output time holding every field: ``fields.xdmf`` + ``fields.h5`` (P2 fields interpolated to
  the mesh degree, DG0 as cell data) or ``fields.pvd`` (VTK, P2 exact), with a JSON sidecar
  ``fields.json`` holding the units; arrays carry the plain field names. A restarted run continues
  the same series (``restart_time``).
* :mod:`.series` reads such a series back without dolfinx (for ``fem-tfm plot``).
* :class:`.walls.WallDiagnostics` writes ``walls.json``: every natural wall's slip, stresses and
  heat fluxes along the wall at each output time.
* :class:`Summary` accumulates the run statistics and writes ``summary.json`` atomically.
* :func:`line_profile` samples every field of a run on a line mesh (the gap of meshes/gap1d.py)
  for ``profile.json``.
* :func:`write_checkpoint` / :func:`read_checkpoint` (:mod:`.checkpoint`, :mod:`.checkpoint_read`) save
  and restore Functions, time, step and a JSON ``extra`` dict so that a killed run resumes exactly:
  per-rank ``.npz`` files in a folder that appears by an atomic rename only once it is complete, keyed
  by the mesh's original cell numbering so that a restart may use another number of ranks. No
  dependency beyond numpy.

See docs/output.md for the file layout, how to open the files in ParaView and the restart rules.
"""
from .checkpoint import CheckpointDamaged, CheckpointError, latest_checkpoint, list_checkpoints, write_checkpoint
from .checkpoint_read import last_read_info, read_checkpoint, restart_point
from .jsonio import atomic_write_json
from .profile import line_profile
from .reductions import field_min_max, global_dofs, integrate
from .summary import SUMMARY_KEYS, Summary, summary_sentence
from .writer import FieldWriter

__all__ = ["FieldWriter", "Summary", "SUMMARY_KEYS", "summary_sentence", "CheckpointError", "CheckpointDamaged",
           "write_checkpoint", "read_checkpoint", "last_read_info", "list_checkpoints",
           "latest_checkpoint", "restart_point", "integrate", "field_min_max",
           "global_dofs", "atomic_write_json", "line_profile"]
