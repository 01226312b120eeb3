"""Code generation: a designed controller as C for a microcontroller (docs/codegen.md)."""

from furutalab.codegen.c import PRECISIONS, CompiledController, ExportResult, compile_shared, cost, export_c
from furutalab.codegen.flops import count_flops

__all__ = ["export_c", "cost", "compile_shared", "CompiledController", "ExportResult", "PRECISIONS", "count_flops"]
