"""An NLP's functions and derivatives as one compiled, cached C library, and IPOPT solvers loaded from it.

CasADi builds the functions IPOPT calls (:data:`NLP_FUNCTIONS`: objective, rows, their gradient and
Jacobian, the Hessian of the Lagrangian) once, from an MX graph whose per-sample work is a mapped
function (a loop in C, not one copy per sample), generates their C code and compiles it through the
package's one compile cache (:func:`cfb_pin.model._codegen.compile_source`). The cache key hashes the
serialized graph (CasADi's plain-data format, never pickle) with :data:`LIBRARY_FORMAT`, the package and
CasADi versions, the compiler and :data:`NLP_FLAGS`: a later run finds the library from the graph alone,
without building the symbolic derivatives again; a damaged library is rebuilt, never loaded.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import casadi as ca

from ..model._codegen import compile_source

__all__ = ["LIBRARY_FORMAT", "NLP_FLAGS", "NLP_FUNCTIONS", "load_nlp", "nlp_library"]

#: The functions ``nlpsol`` asks its NLP for (IPOPT with exact Hessian), generated beside the NLP ``nlp``.
NLP_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")
#: Compiler flags of NLP libraries: -Og compiles ~2x faster than -O1 and runs as fast on these graphs.
NLP_FLAGS = ("-Og", "-fno-math-errno", "-fPIC", "-shared")
#: Version of the code that turns a graph into C (part of the cache key); bump it when that code changes.
LIBRARY_FORMAT = "cfb_pin nlp library 1"


def _oracle(nlp: dict) -> ca.Function:
    return ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])


def _generate(nlp: dict, extra) -> str:
    """C source of the NLP ``nlp``, :data:`NLP_FUNCTIONS` (CasADi's symbolic derivatives) and ``extra``."""
    oracle = _oracle(nlp)
    options = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    solver = ca.nlpsol("cfb_nlp_generator", "ipopt", oracle, options)
    generator = ca.CodeGenerator("cfb_nlp.c", {"with_header": False, "mex": False})
    for function in (oracle, *(solver.get_function(name) for name in NLP_FUNCTIONS), *extra):
        generator.add(function)
    with tempfile.TemporaryDirectory(prefix="cfb_pin_nlp_") as tmp:
        return Path(generator.generate(tmp + os.sep)).read_text()


def nlp_library(name: str, nlp: dict, extra=(), *, use_cache: bool = True) -> Path | None:
    """The compiled library of ``nlp`` (built on first use, then found in the cache), or None.

    Args:
        name: Library name (a prefix of the cached file's name).
        nlp: {"x", "p", "f", "g"} of MX expressions (SX works too, with the per-sample work inlined).
        extra: More CasADi functions of the same graph to compile into the library (loaded by name).
        use_cache: Reuse (and store) the library in the compile cache.

    Returns:
        The library's path; None when there is no compiler or it rejects the code (the caller then
        builds the NLP on CasADi's virtual machine).
    """
    identity = "\n".join([LIBRARY_FORMAT, *NLP_FUNCTIONS, _oracle(nlp).serialize(), *(f.serialize() for f in extra)])
    return compile_source(name, lambda: _generate(nlp, extra), NLP_FLAGS, use_cache=use_cache, identity=identity)


def load_nlp(library: Path, name: str, options: dict, extra=()) -> tuple[ca.Function, tuple]:
    """IPOPT on the NLP of a compiled ``library`` (its functions, not rebuilt), and its ``extra`` functions by name.

    Args:
        library: A library from :func:`nlp_library`.
        name: The solver's name.
        options: ``nlpsol`` options (IPOPT's tolerances and limits are no part of the compiled code).
        extra: Names of the extra functions compiled into the library.
    """
    solver = ca.nlpsol(name, "ipopt", ca.external("nlp", str(library)), options)
    return solver, tuple(ca.external(function, str(library)) for function in extra)
