"""CasADi functions compiled to C with the system compiler, cached on disk by fingerprint.

The collocation layer's per-point kernels (the point function, its reverse derivative, its
Jacobian and its Hessian, the report integrands) are SX functions evaluated at every
collocation point on every IPOPT iteration; CasADi's virtual machine interprets them one
scalar operation at a time. Generated C compiled with ``gcc -O1`` evaluates the same
operations in the same order, about 4× faster (measured on the development model, see
``docs/optimal_control.md``), with results equal to round-off.

Cache: ``$TFSWING_CACHE_DIR`` or ``$XDG_CACHE_HOME/tfswing/ocp`` (default
``~/.cache/tfswing/ocp``); a library is named by the SHA-256 of the generated source, the
compiler and its flags and the CasADi version, so any change of model, problem or tool gives
a new library, and a library is only ever reused for exactly the functions it was built
from. Written atomically (temporary file, then rename), so parallel workers may share it.
``use_cache=False`` compiles into a private temporary folder (removed at exit).
Fallback: with no compiler, or when compilation fails, the functions stay in the virtual
machine and ``CompiledFunctions.note`` says so (which path ran is reported with every
solve).
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import subprocess
import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

# -O1: the NLP functions take half the time of -O0's (TF01 0.65 → 0.34 s, TF02's recommend
# NLP 1.15 → 0.56 s per cold solve; the solve 21–26 % less CPU) for a 2–3× longer first
# compile (6 and 13.5 s); -O2 is no faster than -O1 and compiles longer (docs/optimal_control.md)
FLAGS = ("-O1", "-fPIC", "-shared")
# GCC's garbage collector collects more often: its peak memory compiling TF02's recommend
# NLP at -O1 drops from 292 to 236 MB (the command's 300 MB bar), in the same 11 s
GCC_MEMORY_FLAGS = ("--param=ggc-min-expand=20", "--param=ggc-min-heapsize=32768")
VM = "CasADi virtual machine"


@dataclass
class CompiledFunctions:
    """The functions to call (compiled externals, or the originals on fallback) and how."""

    functions: dict[str, Any]
    compiled: bool
    note: str
    library: str | None = None
    cached: bool = False
    seconds: float = 0.0
    fingerprint: str = ""
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def path(self) -> str:
        """'compiled' or 'virtual machine' (for reports)."""
        return "compiled" if self.compiled else "virtual machine"


def cache_folder() -> Path:
    """``$TFSWING_CACHE_DIR``, else ``$XDG_CACHE_HOME/tfswing/ocp``, else
    ``~/.cache/tfswing/ocp``."""
    explicit = os.environ.get("TFSWING_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tfswing" / "ocp"


def find_compiler(compiler: str | None = None) -> str | None:
    """The C compiler to use: ``compiler``, else ``$CC``, else gcc, else cc (None: none
    found on PATH)."""
    for candidate in (compiler, os.environ.get("CC"), "gcc", "cc"):
        if candidate:
            path = shutil.which(candidate)
            if path:
                return path
            if compiler is not None:
                return None  # an explicit compiler that does not exist: no silent substitute
    return None


_VERSIONS: dict[str, str] = {}


def compiler_flags(compiler: str) -> tuple[str, ...]:
    """``FLAGS``, and with GCC (not clang, whose ``cc`` may stand in) ``GCC_MEMORY_FLAGS``."""
    version = _compiler_version(compiler).lower()
    gcc = ("gcc" in version or "free software foundation" in version) and "clang" not in version
    return FLAGS + GCC_MEMORY_FLAGS if gcc else FLAGS


def _compiler_version(compiler: str) -> str:
    if compiler not in _VERSIONS:
        try:
            output = subprocess.run(
                [compiler, "--version"], capture_output=True, text=True, timeout=30
            ).stdout
            _VERSIONS[compiler] = output.splitlines()[0] if output else compiler
        except (OSError, subprocess.SubprocessError):
            _VERSIONS[compiler] = compiler
    return _VERSIONS[compiler]


_TEMPORARY: list[str] = []


def _temporary_folder() -> Path:
    folder = tempfile.mkdtemp(prefix="tfswing_ocp_")
    if not _TEMPORARY:
        atexit.register(lambda: [shutil.rmtree(f, ignore_errors=True) for f in _TEMPORARY])
    _TEMPORARY.append(folder)
    return Path(folder)


def compile_functions(
    functions: Sequence[Any],
    *,
    name: str = "tfswing_kernels",
    enabled: bool = True,
    use_cache: bool = True,
    compiler: str | None = None,
    folder: Path | str | None = None,
) -> CompiledFunctions:
    """Generate C for ``functions`` (one library), compile it, load each as
    ``casadi.external``; on any failure return the originals (the virtual machine).

    A function whose name starts with ``adj1_`` is the reverse derivative of the function
    named after the prefix: CasADi's ``external`` finds it there by that name.
    """
    import casadi as ca

    originals = {f.name(): f for f in functions}
    if not enabled:
        return CompiledFunctions(originals, False, f"{VM} (compilation off)")
    found = find_compiler(compiler)
    if found is None:
        wanted = compiler or os.environ.get("CC") or "gcc/cc"
        return CompiledFunctions(originals, False, f"{VM} (no C compiler: {wanted} not found)")
    clock = _time.perf_counter()
    generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    for function in functions:
        generator.add(function)
    source = generator.dump()
    flags = compiler_flags(found)
    fingerprint = hashlib.sha256(
        "\n".join([ca.__version__, _compiler_version(found), " ".join(flags), source]).encode()
    ).hexdigest()
    target_folder = Path(folder) if folder is not None else cache_folder()
    if not use_cache:
        target_folder = _temporary_folder()
    library = target_folder / f"{name}_{fingerprint[:32]}.so"
    cached = use_cache and library.exists()
    if not cached:
        try:
            target_folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=target_folder) as work:
                source_file = Path(work) / f"{name}.c"
                source_file.write_text(source)
                built = Path(work) / "library.so"
                result = subprocess.run(
                    [found, *flags, "-o", str(built), str(source_file), "-lm"],
                    capture_output=True,
                    text=True,
                    timeout=600,
                )
                if result.returncode != 0:
                    message = (result.stderr or result.stdout).strip().splitlines()
                    excerpt = message[-1][:200] if message else f"exit {result.returncode}"
                    return CompiledFunctions(
                        originals, False, f"{VM} (compilation failed: {excerpt})"
                    )
                os.replace(built, library)
        except (OSError, subprocess.SubprocessError) as error:
            return CompiledFunctions(originals, False, f"{VM} (compilation failed: {error})")
    try:
        externals = {
            key: ca.external(key, str(library)) for key in originals if not key.startswith("adj1_")
        }
    except RuntimeError as error:
        return CompiledFunctions(originals, False, f"{VM} (loading failed: {str(error)[:200]})")
    seconds = _time.perf_counter() - clock
    how = "cached" if cached else f"compiled in {seconds:.1f} s"
    return CompiledFunctions(
        externals,
        True,
        f"compiled C ({Path(found).name} {' '.join(FLAGS[:1])}, {how}: {library})",
        str(library),
        cached,
        seconds,
        fingerprint,
    )
