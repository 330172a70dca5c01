"""Run the chapter notebooks through papermill, with their parameter names checked.

Papermill only warns when a parameter is not in the notebook's ``parameters`` cell, so a typo would
silently run the defaults. :func:`prepare` and :func:`execute` refuse unknown names instead.

Parameter values are Python literals (:func:`ast.literal_eval`: numbers, strings, booleans, None,
and tuples, lists, dicts and sets of them); on the command line a value that is not a literal is
taken as a string. They are injected as the same literals: papermill alone writes a tuple as its
string and a dict's keys as strings.

:func:`execute` talks to its kernel over IPC (Unix sockets in a private temporary folder), not TCP:
no port is opened, and the kernel does not print its "running over TCP without encryption" warning
into the progress bar.

Command line (used by the Makefile)::

    python -m shimmylib.compendium.nbrun prepare IN.ipynb OUT.ipynb -p quality test
    python -m shimmylib.compendium.nbrun execute IN.ipynb OUT.ipynb -p quality paper
"""

from __future__ import annotations

import argparse
import ast
import json
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["notebook_parameters", "validate_parameters", "parse_value", "prepare", "execute"]


def _cells(notebook: Path | str) -> list[dict]:
    """The cells of ``notebook``; ``ValueError`` naming the file if it is not a Jupyter notebook."""
    try:
        nb = json.loads(Path(notebook).read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{notebook} is not a Jupyter notebook (not JSON text: {exc})") from None
    if not isinstance(nb, dict) or not isinstance(nb.get("cells"), list):
        raise ValueError(f"{notebook} is not a Jupyter notebook (no list of cells)")
    return nb["cells"]


def notebook_parameters(notebook: Path | str) -> dict[str, Any]:
    """Names and default values assigned in the cell tagged ``parameters``.

    Raises :class:`ValueError` naming the file if it is not a notebook, has no such cell, or the
    cell is not Python assigning literal values.
    """
    for cell in _cells(notebook):
        if "parameters" in cell.get("metadata", {}).get("tags", []):
            source = cell["source"] if isinstance(cell["source"], str) else "".join(cell["source"])
            try:
                tree = ast.parse(source)
            except SyntaxError as exc:
                raise ValueError(f"{notebook}: the parameters cell is not valid Python ({exc})") from None
            out = {}
            for node in tree.body:
                targets = node.targets if isinstance(node, ast.Assign) else (
                    [node.target] if isinstance(node, ast.AnnAssign) else [])
                for t in targets:
                    if isinstance(t, ast.Name):
                        try:
                            out[t.id] = ast.literal_eval(node.value) if node.value is not None else None
                        except ValueError:
                            raise ValueError(f"{notebook}: parameter {t.id!r} has a default that is not a "
                                             f"Python literal: {ast.unparse(node.value)}") from None
            return out
    raise ValueError(f"{notebook} has no cell tagged 'parameters'")


def validate_parameters(notebook: Path | str, parameters: dict[str, Any]) -> None:
    """Raise :class:`ValueError` naming any parameter the notebook does not declare."""
    known = notebook_parameters(notebook)
    unknown = sorted(set(parameters) - set(known))
    if unknown:
        raise ValueError(f"{Path(notebook).name} has no parameter(s) {unknown}; it declares {sorted(known)}")


def _literal_translator():
    """A papermill translator for Python kernels that injects every literal as itself."""
    from papermill.translators import PythonTranslator

    class LiteralTranslator(PythonTranslator):
        @classmethod
        def translate(cls, val):
            if isinstance(val, tuple):
                return f"({', '.join(map(cls.translate, val))}{',' if len(val) == 1 else ''})"
            if isinstance(val, (set, frozenset)):
                text = f"{{{', '.join(map(cls.translate, val))}}}" if val else "set()"
                return text if isinstance(val, set) else f"frozenset({text})"
            if isinstance(val, (complex, bytes)):
                return repr(val)
            return super().translate(val)

        @classmethod
        def translate_dict(cls, val):
            return f"{{{', '.join(f'{cls.translate(k)}: {cls.translate(v)}' for k, v in val.items())}}}"

    return LiteralTranslator


def _papermill(notebook: Path | str, output: Path | str, parameters: dict[str, Any], **kwargs: Any) -> None:
    import papermill as pm
    from papermill.translators import papermill_translators

    validate_parameters(notebook, parameters)
    Path(output).parent.mkdir(parents=True, exist_ok=True)
    papermill_translators.register("python", _literal_translator())
    pm.execute_notebook(str(notebook), str(output), parameters=parameters, **kwargs)


def prepare(notebook: Path | str, output: Path | str, parameters: dict[str, Any]) -> None:
    """Write ``output``: the notebook with parameters injected, not executed (nbval runs it)."""
    _papermill(notebook, output, parameters, prepare_only=True, progress_bar=False)


def execute(notebook: Path | str, output: Path | str, parameters: dict[str, Any],
            cwd: Path | str | None = None, progress_bar: bool = True) -> None:
    """Execute the notebook with ``parameters`` into ``output`` (cells run in ``cwd``), its kernel
    reached over IPC (see the module docstring)."""
    from traitlets.config import Config

    with tempfile.TemporaryDirectory(prefix="nbrun-") as sockets:
        ipc = Config({"KernelManager": {"transport": "ipc", "ip": str(Path(sockets) / "kernel")}})
        _papermill(notebook, output, parameters, cwd=str(cwd or Path(notebook).parent),
                   progress_bar=progress_bar, config=ipc)


def parse_value(text: str) -> Any:
    """``text`` as a Python literal, or ``text`` itself if it is not one.

    >>> parse_value("(0.0, 1.0)"), parse_value("test"), parse_value("'1'")
    ((0.0, 1.0), 'test', '1')
    """
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m shimmylib.compendium.nbrun", description=__doc__.split("\n")[0])
    ap.add_argument("action", choices=["prepare", "execute"])
    ap.add_argument("notebook")
    ap.add_argument("output")
    ap.add_argument("-p", "--parameter", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"))
    args = ap.parse_args(argv)
    params = {k: parse_value(v) for k, v in args.parameter}
    if args.action == "prepare":
        prepare(args.notebook, args.output, params)
    else:
        execute(args.notebook, args.output, params)


if __name__ == "__main__":
    main()
