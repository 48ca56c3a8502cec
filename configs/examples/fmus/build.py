"""Build the example external FMUs next to this file (or into DEST): PythonFMU (FMI 2.0 CS) and
pythonfmu3 (FMI 3.0 CS, FMI 3.0 ME-only). These stand for FMUs made by another tool than hetcov's.
Needs the `examples` extra (pythonfmu, pythonfmu3): `pip install 'hetcov[examples]'`; `make setup`
installs them into .venv.

    python configs/examples/fmus/build.py [DEST]
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCES = {"ExtSingleIntegrator.fmu": ("pythonfmu", "ext_single_integrator.py"),
           "ExtSiFmi3.fmu": ("pythonfmu3", "ext_si_fmi3.py"),
           "ExtSiMe.fmu": ("pythonfmu3", "ext_si_me.py"),
           "ExtDiffDrive.fmu": ("pythonfmu", "ext_diff_drive.py")}


def build(dest=HERE, names=None):
    """Build (when missing or older than its source) and return {file name: path}."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, (tool, script) in SOURCES.items():
        if names is not None and name not in names:
            continue
        target, source = dest / name, HERE / script
        if not target.exists() or target.stat().st_mtime < source.stat().st_mtime:
            if tool == "pythonfmu":
                from pythonfmu.builder import FmuBuilder
            else:
                from pythonfmu3.builder import FmuBuilder
            built = Path(FmuBuilder.build_FMU(source, dest=dest, needsExecutionTool="false"))
            if built != target:                # the file is named after the model class
                built.replace(target)
        out[name] = target
    return out


MISSING = ("build.py: needs pythonfmu and pythonfmu3: pip install 'hetcov[examples]' (in a checkout "
           "after `make setup`: .venv/bin/python configs/examples/fmus/build.py)")

if __name__ == "__main__":
    try:
        built = build(sys.argv[1] if len(sys.argv) > 1 else HERE)
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] not in ("pythonfmu", "pythonfmu3"):
            raise
        print(MISSING, file=sys.stderr)
        sys.exit(2)
    for name, path in built.items():
        print(path)
