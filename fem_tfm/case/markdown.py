"""docs/case-files.md, generated from the case schema:  .venv/bin/python -m fem_tfm.case.markdown docs/case-files.md"""
import sys

from .schema import REQUIRED, Derived, interval_text
from .tomlio import toml_value
from .twofluid import SCHEMA

__all__ = ["schema_markdown", "DOC_INTRO"]


DOC_INTRO = """\
# Case files

A run of fem-tfm is configured by one TOML file, and only by it: `cases/fluidised_bed.toml` (the
OpenFOAM fluidisedBed tutorial bed) and `cases/shear_flow.toml` (a dry granular Couette flow) are
examples. `fem_tfm.case.load_case(path, overrides)` reads it, fills in the defaults and validates
everything before anything is built; the first problem stops the run with a message that names
the key, its value and what is allowed, e.g.

    invalid particles.d = -0.0003: allowed (0, inf) m
    invalid walls.top = 'top': allowed a boundary of the mesh: inlet, outlet, left_wall, right_wall

Unknown keys are errors (they list the keys of their section), as are wrong types. Single values
can be changed without editing the file: an override `section.key=value` (`time.dt=1e-4`,
`walls.left_wall.mu=0.3`, `gas.enabled=false`, `closures.drag=wen_yu`; the value is read as a TOML
value, a bare word as a string) is applied before validation, so it is checked like the file.

Boundary names (`[walls.NAME]`, `inlet.boundary`, `outlet.boundary`) must be boundaries (facet
groups) of the mesh; they are checked on loading when the geometry script declares `BOUNDARIES`,
otherwise (a .msh file) once the mesh is read. `mesh.script` names a built-in mesh (`bed2d`,
`bed3d`, `gap1d`: the scripts of `meshes/`, shipped with the package) or the path of a script;
a relative path (`mesh.script`, `mesh.file`) is read from the case file's folder, then from the
working directory, so a case copied with its mesh, or naming a built-in one, runs from anywhere.
The resolved case (`case_to_dict`, `case_to_toml`) is what a run writes next to its results.

`fem-tfm check CASE [--set KEY=VALUE] [--end-time T]` runs every check `fem-tfm run` makes
before its first step (`fem_tfm/preview.py`): it builds or reads the mesh, refuses a boundary the
mesh lacks, a slip wall that is not straight along a coordinate axis, a mesh whose dimension does
not match `physics.gravity`, an initial bed taller than the column and an end time not after the
start, and prints the mesh (cells, cell sizes, extent), the unknowns and dofs, the stabilisations
that are on, the times, the outputs, the boundaries and what each wall model reads. It warns (on stderr) about keys set where
the run does not read them ("read only with ..." below), keys the chosen wall model does not read
and mesh boundaries the case leaves unnamed; it exits 0 on a valid case and 2 on an error.

This reference is generated from the schema in `fem_tfm/case/twofluid.py` (its time, discretisation, solver
and output sections in `numerics_sections.py`); after changing the schema run
`.venv/bin/python -m fem_tfm.case.markdown docs/case-files.md` (a test fails while it is out of date).
"""


def _required_when(required_if):
    """'unless physics.steady' for (key, False), else 'when `time.control = "courant"`'."""
    key, value = required_if
    return f"unless {key}" if value is False else f"when `{key} = {toml_value(value)}`"


def _doc_default(key):
    d = key.default
    if d is REQUIRED:
        return "required" + (f" {_required_when(key.required_if)}" if key.required_if else "")
    if key.required_if is not None:
        return f"required {_required_when(key.required_if)}" + ("" if d is None else f", else `{toml_value(d)}`")
    if isinstance(d, Derived):
        return d.doc
    if d is None:
        return "not set"
    return f"`{toml_value(d)}`"


def _doc_allowed(key):
    if key.type in ("real", "integer"):
        return key.type + " in " + interval_text(key)
    if key.type in ("choice", "list"):
        names = ", ".join(f"`{c}`" for c in key.choice_list())
        return ("one of " if key.type == "choice" else "list of ") + names
    if key.type == "vector":
        n = key.length if isinstance(key.length, str) else " or ".join(str(x) for x in key.length)
        return f"{n} reals" if not isinstance(key.length, str) else f"reals, as many as {n}"
    return {"bool": "`true`, `false`", "string": "string", "path": "path"}[key.type]


def _doc_condition(condition):
    key, value = condition
    return f"while `{key}` is not set" if value is None else f"with `{key} = {toml_value(value)}`"


def schema_markdown():
    """docs/case-files.md: the hand-written intro and one table per section, from SCHEMA."""
    out = [DOC_INTRO]
    for section in SCHEMA:
        title = f"[{section.path}.NAME]" if section.form == "tables" else f"[{section.path}]"
        out.append(f"\n## `{title}`\n\n{section.doc}")
        if section.optional:
            out.append("\nOptional section" + (f" (required when `{section.required_if[0]} = "
                                               f"{toml_value(section.required_if[1])}`)"
                                               if section.required_if else "") + ".")
        if section.used_if:
            out.append(f"\nRead only {_doc_condition(section.used_if)}.")
        if section.keys:
            out.append("\n| key | default | allowed | unit | meaning |\n|---|---|---|---|---|")
            for k in section.keys:
                read = f" (read only {_doc_condition(k.used_if)})" if k.used_if else ""
                out.append(f"| `{k.name}` | {_doc_default(k)} | {_doc_allowed(k)} | {k.unit} | {k.doc}{read} |")
        for rule in section.rules:
            out.append(f"\nCheck: {rule.doc}.")
        if section.moved:
            out.append("\nMoved: " + ", ".join(f"`{old}` to `{new}`" for old, new, _ in section.moved) +
                       " (a case that sets one here is refused with an error naming its new key).")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    text = schema_markdown()
    if len(sys.argv) > 1:
        with open(sys.argv[1], "w", encoding="utf-8") as f:
            f.write(text)
        print(sys.argv[1])
    else:
        sys.stdout.write(text)
