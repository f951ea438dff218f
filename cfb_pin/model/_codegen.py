"""Compile CasADi functions to shared libraries with the system C compiler, cached between runs.

Each library holds the generated function and a small batch driver that evaluates it over the rows
of a population (``<name>_batch``), called through ctypes (which releases the GIL, so threads run
on all cores). The cache lives in ``$CFB_PIN_CACHE`` (default ``~/.cache/cfb_pin``), keyed by a hash
of the generated C source, the package and CasADi versions, the compiler and its flags, so a changed
model never loads stale code. Where no compiler works, callers fall back to CasADi's virtual
machine with a :class:`CompilerWarning`.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

__all__ = ["CompilerWarning", "CompiledFunction", "cache_dir", "compile_function", "find_compiler"]

DEFAULT_FLAGS = ("-O3", "-fno-math-errno", "-fPIC", "-shared")

_DRIVER = r"""
#include <stdlib.h>
CASADI_SYMBOL_EXPORT int {name}_batch(long long n, const casadi_real** in, const long long* in_stride,
                                      casadi_real** out, const long long* out_stride) {{
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  long long i;
  int k, status = 0;
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real* w;
  {name}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = (const casadi_real**) malloc(sizeof(casadi_real*) * (sz_arg > 0 ? sz_arg : 1));
  res = (casadi_real**) malloc(sizeof(casadi_real*) * (sz_res > 0 ? sz_res : 1));
  iw = (casadi_int*) malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  w = (casadi_real*) malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  if (!arg || !res || !iw || !w) status = -1;
  for (i = 0; status == 0 && i < n; ++i) {{
    for (k = 0; k < {n_in}; ++k) arg[k] = in[k] + i * in_stride[k];
    for (k = 0; k < {n_out}; ++k) res[k] = out[k] + i * out_stride[k];
    status = {name}(arg, res, iw, w, 0);
  }}
  free(arg); free(res); free(iw); free(w);
  return status;
}}
"""


class CompilerWarning(RuntimeWarning):
    """No working C compiler: CasADi's (slower) virtual machine is used instead."""


def cache_dir() -> Path:
    """Folder of compiled functions (``$CFB_PIN_CACHE`` or ``~/.cache/cfb_pin``)."""
    root = os.environ.get("CFB_PIN_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "cfb_pin")
    return Path(root)


def find_compiler() -> str | None:
    """The C compiler to use (``$CC``, else gcc, cc, clang on PATH), or None."""
    for candidate in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


@dataclass(frozen=True)
class CompiledFunction:
    """A compiled CasADi function: the CasADi ``external`` and the ctypes batch driver.

    Attributes:
        function: ``casadi.external`` of the compiled code (same signature as the source function).
        library: Path of the shared library.
    """

    function: ca.Function
    library: Path

    def __post_init__(self):
        handle = ctypes.CDLL(str(self.library))
        batch = getattr(handle, f"{self.function.name()}_batch")
        batch.restype = ctypes.c_int
        batch.argtypes = [
            ctypes.c_longlong,
            ctypes.POINTER(ctypes.c_void_p),
            ctypes.POINTER(ctypes.c_longlong),
            ctypes.POINTER(ctypes.c_void_p),
            ctypes.POINTER(ctypes.c_longlong),
        ]
        object.__setattr__(self, "_batch", batch)

    def batch(self, inputs, outputs) -> None:
        """Evaluate over rows: ``inputs``/``outputs`` are C-contiguous float64 arrays.

        An input or output of shape (n, size) advances by one row per evaluation; an input of shape
        (size,) is shared by all rows. Outputs are written in place.
        """
        n = outputs[0].shape[0]
        for array in (*inputs, *outputs):
            if array.dtype != np.float64 or not array.flags.c_contiguous:
                raise TypeError("batch arrays must be C-contiguous float64")
        in_ptr = (ctypes.c_void_p * len(inputs))(*[a.ctypes.data for a in inputs])
        in_stride = (ctypes.c_longlong * len(inputs))(*[a.shape[1] if a.ndim == 2 else 0 for a in inputs])
        out_ptr = (ctypes.c_void_p * len(outputs))(*[a.ctypes.data for a in outputs])
        out_stride = (ctypes.c_longlong * len(outputs))(*[a.shape[1] for a in outputs])
        status = self._batch(n, in_ptr, in_stride, out_ptr, out_stride)
        if status != 0:
            raise RuntimeError(f"compiled batch evaluation of {self.function.name()} failed (status {status})")


def compile_function(function: ca.Function, *, flags=DEFAULT_FLAGS, use_cache: bool = True) -> CompiledFunction | None:
    """Compile ``function`` with its batch driver, or return None (with a :class:`CompilerWarning`).

    Args:
        function: A CasADi function with dense inputs/outputs and code generation support.
        flags: Compiler flags.
        use_cache: Reuse (and store) the shared library in :func:`cache_dir`.
    """
    from .._version import __version__

    compiler = find_compiler()
    if compiler is None:
        warnings.warn(
            "No C compiler found (set $CC or install gcc); using CasADi's virtual machine, which is "
            "several times slower",
            CompilerWarning,
            stacklevel=2,
        )
        return None
    name = function.name()
    with tempfile.TemporaryDirectory(prefix="cfb_pin_cg_") as tmp:
        generator = ca.CodeGenerator(f"{name}.c", {"with_header": False, "mex": False})
        generator.add(function)
        source_path = Path(generator.generate(tmp + os.sep))
        driver = _DRIVER.format(name=name, n_in=function.n_in(), n_out=function.n_out())
        source = source_path.read_text() + driver
        source_path.write_text(source)
        key = hashlib.sha256(
            f"{source}|{__version__}|{ca.__version__}|{' '.join(flags)}|{compiler}".encode()
        ).hexdigest()[:20]
        target = cache_dir() / f"{name}_{key}.so"
        if not (use_cache and target.exists()):
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_name(f"{target.stem}.{os.getpid()}.tmp.so")
            result = subprocess.run(
                [compiler, *flags, str(source_path), "-o", str(partial), "-lm"], capture_output=True, text=True
            )
            if result.returncode != 0:
                warnings.warn(
                    f"Compiling {name} with {compiler} failed ({result.stderr.strip()[:500]}); using "
                    "CasADi's virtual machine",
                    CompilerWarning,
                    stacklevel=2,
                )
                partial.unlink(missing_ok=True)
                return None
            os.replace(partial, target)  # atomic: concurrent processes never load a half-written file
    return CompiledFunction(ca.external(name, str(target)), target)
