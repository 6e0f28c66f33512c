"""The API reference builds with warnings as errors (docs/conf.py; about 20 s of CPU)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_sphinx_build_has_no_warnings(tmp_path):
    out = subprocess.run([sys.executable, "-m", "sphinx", "-E", "-W", "--keep-going", "-q", "-b", "html",
                          str(ROOT / "docs"), str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-5000:]
    api = (tmp_path / "generated" / "xarray.Dataset.sed.Z.html").read_text()
    assert "z_r" in api and "kwargs" not in api
    for page in ("readme", "notebooks/01_quickstart", "api", "changelog", "generated/sedxr.units.to_si"):
        assert (tmp_path / f"{page}.html").exists(), page


# public functions of the API reference (113) whose numpydoc docstring leaves parameters
# undocumented (PR01) or has no Examples section (EX01): the counts may only go down
PR01_AT_MOST, EX01_AT_MOST = 0, 52


def test_docstring_coverage_does_not_regress():
    import importlib
    import inspect

    from numpydoc.validate import validate

    modules = [line.strip() for line in (ROOT / "docs" / "api.rst").read_text().splitlines()
               if line.strip().startswith("sedxr.")]
    names = {f"{obj.__module__}.{obj.__qualname__}" for m in modules for obj in
             (getattr(importlib.import_module(m), n) for n in importlib.import_module(m).__all__)
             if inspect.isfunction(obj)}
    codes = {name: {e[0] for e in validate(name)["errors"]} for name in names}
    undocumented = sorted(n for n, c in codes.items() if "PR01" in c)
    no_examples = sorted(n for n, c in codes.items() if "EX01" in c)
    assert len(undocumented) <= PR01_AT_MOST, undocumented
    assert len(no_examples) <= EX01_AT_MOST, no_examples
