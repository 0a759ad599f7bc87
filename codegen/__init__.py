"""CasADi -> C: generate, compile, cache by content hash, load; benchmark machinery."""

from .compile import CompiledFunction, cache_dir, compile_solver, find_compiler
from .errors import CodegenError, CompilerNotFound

__all__ = [
    "compile_solver",
    "CompiledFunction",
    "cache_dir",
    "find_compiler",
    "CodegenError",
    "CompilerNotFound",
]
