"""CasADi -> C: generate, compile, cache by content hash, load; benchmark machinery."""

from .compile import CompiledFunction, cache_dir, compile_solver, find_compiler, generate_source
from .errors import CacheWarning, CodegenError, CompilerNotFound

__all__ = [
    "compile_solver",
    "generate_source",
    "CompiledFunction",
    "cache_dir",
    "find_compiler",
    "CodegenError",
    "CompilerNotFound",
    "CacheWarning",
]
