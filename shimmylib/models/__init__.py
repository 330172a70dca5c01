"""The physics: Table 1 parameters, the tyre, the towed wheel with its NLTVA (each a SymPy model)."""

from pathlib import Path

from .parameters import Absorber, Params

__all__ = ["Absorber", "Params", "SOURCES"]

#: The files every model's expressions are built from: all modules of this package (the symbolic
#: parts of the models use only this package and SymPy; the code generator is hashed by
#: :func:`~shimmylib.engines.system.from_source` itself). Editing any of them gives every model new
#: generated code, once.
SOURCES: tuple[Path, ...] = tuple(sorted(Path(__file__).parent.glob("*.py")))
