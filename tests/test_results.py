"""Recorded claims, the reproduction table, the on-disk cache and notebook parameter checks."""

import json
import re

import numpy as np
import pytest

from shimmylib.compendium import nbrun, results
from shimmylib.runtime import cache


def test_claims_are_written_atomically_and_read_back(tmp_path):
    rec = results.Recorder("nb", directory=tmp_path)
    rec.claim("3.1", "x", paper=1.0, ours=1.004, rel_tol=0.01)
    rec.claim("3.1", "y", paper=2.0, ours=2.5, rel_tol=0.01, note="differs: see text")
    rec.claim("3.1", "x", paper=1.0, ours=1.2, rel_tol=0.01, note="replaced")  # same quantity: replaced
    rec.value("n", np.int64(3))
    data = json.loads((tmp_path / "nb.json").read_text())
    assert [c["quantity"] for c in data["claims"]] == ["y", "x"] and data["values"] == {"n": 3}
    rows = results.load_claims(tmp_path)
    assert [r["verdict"] for r in rows] == [False, False]
    assert {results.tolerance_text(r) for r in rows} == {"1.0% rel."}
    assert not list(tmp_path.glob(".*tmp"))  # no temporary files left behind


def test_qualitative_claims_need_an_explicit_verdict(tmp_path):
    rec = results.Recorder("nb", directory=tmp_path)
    assert rec.claim("4", "folds merge", paper="yes", ours="yes", agrees=True).verdict()
    with pytest.raises(ValueError, match="verdict"):
        rec.claim("4", "bad", paper="a", ours="b")
    assert not results.Claim("s", "q", paper=1.0, ours=float("nan"), rel_tol=1.0).verdict()


def test_files_written_before_the_new_fields_still_load(tmp_path):
    old = {"notebook": "nb", "values": {}, "claims": [
        {"section": "3.1", "quantity": "x", "paper": 1.0, "ours": 1.2, "rel_tol": 0.01, "abs_tol": 0.0,
         "agrees": None, "note": "", "verdict": False},
        {"section": "4", "quantity": "q", "paper": "a", "ours": "a", "rel_tol": 0.0, "abs_tol": 0.0,
         "agrees": True, "note": "n", "verdict": True}]}
    (tmp_path / "nb.json").write_text(json.dumps(old))
    x, q = results.load_claims(tmp_path)
    assert (x["beyond_paper"], x["check"], x["cause"], x["verdict"]) == (False, False, "", False)
    assert q["verdict"] is True and x["anchor"] == results.claim_anchor("x") != q["anchor"]
    del old["claims"][0]["verdict"]  # files from before the verdict was stored
    (tmp_path / "nb.json").write_text(json.dumps(old))
    assert [r["verdict"] for r in results.load_claims(tmp_path)] == [False, True]
    del old["claims"][0]["ours"]
    (tmp_path / "nb.json").write_text(json.dumps(old))
    with pytest.raises(ValueError, match="nb.json"):
        results.load_claims(tmp_path)


def test_the_stored_verdict_is_written_and_must_match_the_fields(tmp_path):
    rec = results.Recorder("nb", directory=tmp_path)
    rec.claim("3.1", "x", paper=1.0, ours=1.004, rel_tol=0.01)
    rec.claim("4", "q", paper="a", ours="b", agrees=False)
    path = tmp_path / "nb.json"
    data = json.loads(path.read_text())
    assert [c["verdict"] for c in data["claims"]] == [True, False]  # for readers without this module
    data["claims"][0]["rel_tol"] = 1e-3  # edited by hand: the stored verdict no longer holds
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"nb\.json: claim 'x' stores verdict True, but .* give False"):
        results.load_claims(tmp_path)


def test_beyond_the_paper_claims_need_no_paper_value(tmp_path):
    rec = results.Recorder("08", directory=tmp_path)
    assert rec.claim("8", "brush tyre v_min", paper=None, ours=0.31, beyond_paper=True).verdict() is None
    assert rec.claim("8", "two solvers agree", paper=None, ours=1e-9, beyond_paper=True, agrees=True).verdict()
    with pytest.raises(ValueError, match="verdict"):
        rec.claim("4.1", "no paper value", paper=None, ours=0.31)
    row, tested = results.load_claims(tmp_path)
    assert row["beyond_paper"] and row["verdict"] is None and tested["verdict"] is True
    assert results.tolerance_text(row) == "" and results.tolerance_text(tested) == "qualitative"


def test_claims_mark_their_cell_in_a_kernel_only(tmp_path, monkeypatch, capsys):
    shown = []
    rec = results.Recorder("nb", directory=tmp_path)
    rec.claim("3.1", "x", paper=1.0, ours=1.0, rel_tol=0.1)
    assert capsys.readouterr().out == ""  # no kernel: nothing displayed

    class Kernel:
        kernel = object()

    import IPython
    import IPython.display

    monkeypatch.setattr(IPython, "get_ipython", lambda: Kernel())
    monkeypatch.setattr(IPython.display, "publish_display_data", shown.append)
    rec.claim("3.1", "k_nl = 0: fold (V = 13.3)", paper=1.0, ours=1.0, rel_tol=0.1)
    anchor = results.claim_anchor("k_nl = 0: fold (V = 13.3)")
    assert shown == [{"text/html": f'<span id="{anchor}"></span>'}]
    assert re.fullmatch(r"claim-[a-z0-9-]+-[0-9a-f]{6}", anchor) and anchor != results.claim_anchor("x")


def test_cache_computes_once_per_key(tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return {"a": np.arange(3.0)}

    first = cache.cached_arrays("demo", {"k": 1}, compute, directory=tmp_path)
    second = cache.cached_arrays("demo", {"k": 1}, compute, directory=tmp_path)
    other = cache.cached_arrays("demo", {"k": 2}, compute, directory=tmp_path)
    assert len(calls) == 2 and np.array_equal(first["a"], second["a"]) and np.array_equal(other["a"], first["a"])
    assert cache.cache_key("demo", {"k": 1}) != cache.cache_key("demo", {"k": 2})


def test_notebook_parameters_are_read_and_unknown_names_refused(tmp_path):
    import nbformat as nbf

    nb = nbf.v4.new_notebook()
    nb.cells = [nbf.v4.new_code_cell("quality = 'book'\nn: int = 3", metadata={"tags": ["parameters"]})]
    path = tmp_path / "t.ipynb"
    nbf.write(nb, path)
    assert nbrun.notebook_parameters(path) == {"quality": "book", "n": 3}
    nbrun.validate_parameters(path, {"n": 5})
    with pytest.raises(ValueError, match="qualty"):
        nbrun.validate_parameters(path, {"qualty": "test"})
