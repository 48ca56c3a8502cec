"""Build the hetcov agent FMUs from the C sources in fmus/ with the system C compiler.

Each FMU is one zip: modelDescription.xml (printed by fmus/common/describe.c from the model's own
variable table, so the table in model.c is the single source of truth), binaries/<platform>/<kind>.so
and sources/ (wrapper, laws and model, listed in the model description so fmpy can rebuild the
binary). A model is one of contracts.MODELS: an agent kind (kinematics and inner controller in one
FMU) or a kind's standalone controller or plant. FMI headers come from the installed fmpy.
`fmu_path(kind)` builds on first use and caches the result
in hetcov's cache (hetcov.fmus.cache: $HETCOV_CACHE, default ~/.cache/hetcov), keyed by a hash of
everything that goes into it. `stepper_path()` does the same for the batch stepper
(common/stepper.c), the shared library the in-process transport steps many FMI 2.0 instances with."""

from __future__ import annotations

import os
import tempfile
import uuid
import zipfile
from pathlib import Path

from .. import native
from ..contracts import KINDS, MODELS
from ..errors import HetcovError
from ..native import CFLAGS, find_compiler, run_tool as _run
from .cache import cache_root

FMUS_DIR = Path(__file__).resolve().parent
COMMON = ("common/fmi2_wrapper.c", "common/fmi2_wrapper.h", "common/laws.c", "common/laws.h")
DESCRIBE = "common/describe.c"
STEPPER = "common/stepper.c"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


def fmi_include_dir() -> Path:
    import fmpy

    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise HetcovError(f"FMI 2.0 headers not found in the installed fmpy ({path})")
    return path


def _check_kind(kind: str) -> None:
    if kind not in MODELS:
        raise HetcovError(f"unknown FMU model {kind!r}; expected one of {', '.join(MODELS)}")


def _inputs(kind: str) -> list[tuple[str, Path]]:
    """Every file whose content determines the FMU, by a stable name."""
    files = [(rel, FMUS_DIR / rel) for rel in (*COMMON, DESCRIBE, f"{kind}/model.c")]
    include = fmi_include_dir()
    files += [(f"fmpy/{name}", include / name) for name in FMI_HEADERS]
    files.append(("fmus/build.py", Path(__file__).resolve()))
    return files


def _digest(files) -> str:
    return native.digest(files)


def source_digest(kind: str) -> str:
    _check_kind(kind)
    return _digest(_inputs(kind))


def _platform() -> tuple[str, str]:
    import fmpy

    return fmpy.platform, fmpy.sharedLibraryExtension


def build_fmu(kind: str, out_file: str | os.PathLike) -> Path:
    """Compile one FMU and write it atomically to out_file (temp file + rename)."""
    _check_kind(kind)
    out_file = Path(out_file)
    try:
        out_file.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HetcovError(f"cannot create the FMU directory {out_file.parent}: {exc.strerror}") from None
    cc = find_compiler()
    digest = source_digest(kind)
    guid = "{" + str(uuid.UUID(digest[:32])) + "}"
    platform, ext = _platform()
    common = FMUS_DIR / "common"
    model = FMUS_DIR / kind / "model.c"
    includes = ["-I", str(fmi_include_dir()), "-I", str(common)]
    with tempfile.TemporaryDirectory(prefix=f"hetcov-{kind}-") as tmp:
        tmp = Path(tmp)
        lib = tmp / f"{kind}{ext}"
        laws = common / "laws.c"
        _run(cc + CFLAGS + ["-shared", "-fPIC", f'-DMODEL_GUID="{guid}"', *includes, "-o", str(lib),
                            str(common / "fmi2_wrapper.c"), str(model), str(laws), "-lm"], tmp, f"compiling {kind}")
        describe = tmp / "describe"
        _run(cc + CFLAGS + [*includes, "-o", str(describe), str(common / "describe.c"), str(model), str(laws),
                            "-lm"], tmp, f"compiling the {kind} model description generator")
        xml = _run([str(describe), guid], tmp, f"writing the {kind} model description")
        try:
            fd, partial = tempfile.mkstemp(prefix=f".{kind}-", suffix=".fmu.part", dir=out_file.parent)
        except OSError as exc:
            raise HetcovError(f"cannot write to {out_file.parent}: {exc.strerror}") from None
        os.close(fd)
        try:
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", xml)
                z.write(lib, f"binaries/{platform}/{kind}{ext}")
                z.write(common / "fmi2_wrapper.c", "sources/fmi2_wrapper.c")
                z.write(common / "fmi2_wrapper.h", "sources/fmi2_wrapper.h")
                z.write(common / "laws.c", "sources/laws.c")
                z.write(common / "laws.h", "sources/laws.h")
                z.write(model, "sources/model.c")
            os.replace(partial, out_file)
        except BaseException:
            Path(partial).unlink(missing_ok=True)
            raise
    return out_file


def build_fmus(out_dir: str | os.PathLike, models=KINDS) -> dict[str, Path]:
    """Build FMUs into out_dir as <model>.fmu: the three agent kinds by default, or the given models
    (MODELS: the kinds and their standalone controllers and plants)."""
    out_dir = Path(out_dir)
    for model in models:
        _check_kind(model)
    return {model: build_fmu(model, out_dir / f"{model}.fmu") for model in models}


def cache_dir() -> Path:
    """Where fmu_path keeps the built FMUs: the fmus/ folder of hetcov's cache."""
    return cache_root() / "fmus"


def fmu_path(kind: str) -> Path:
    """The cached FMU of this kind, built first if the sources changed since the last build."""
    path = cache_dir() / f"{kind}-{source_digest(kind)[:16]}.fmu"
    if not path.is_file():
        build_fmu(kind, path)
    return path


def _stepper_inputs() -> list[tuple[str, Path]]:
    include = fmi_include_dir()
    return [(STEPPER, FMUS_DIR / STEPPER), ("fmpy/fmi2TypesPlatform.h", include / "fmi2TypesPlatform.h"),
            ("fmpy/fmi2FunctionTypes.h", include / "fmi2FunctionTypes.h")]


def stepper_path() -> Path:
    """The cached batch stepper library (common/stepper.c), compiled first if its source changed."""
    return native.shared_library("stepper", FMUS_DIR / STEPPER, _stepper_inputs(), cache_dir(),
                                 includes=[fmi_include_dir()], what="compiling the batch stepper")
