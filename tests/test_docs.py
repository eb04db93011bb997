"""The documentation site: API pages cover every public name, and `mkdocs build --strict` passes."""

import importlib
import importlib.util
import inspect
import os
import re
import subprocess
import sys

import pytest
from conftest import ROOT

import flapjax as fj

DOCS = ROOT / "docs"
API = DOCS / "api"

#: modules that are part of the public API and get a page of their own (params and outputs once
#: they exist).
PUBLIC_MODULES = [
    "flapjax.model", "flapjax.wing", "flapjax.modes", "flapjax.kinematics", "flapjax.aero",
    "flapjax.solve", "flapjax.loads", "flapjax.sweeps", "flapjax.calibration", "flapjax.design",
    "flapjax.config", "flapjax.presets", "flapjax.signal", "flapjax.data", "flapjax.ringdown",
    "flapjax.plot", "flapjax.errors", "flapjax.params", "flapjax.outputs", "flapjax.posterior",
    "flapjax.manifest",
]

# `| [`name`][target] |` (an object, by its documented path) or `| [`name`](page.md) |` (a module)
ROW = re.compile(r"^\| \[`(?P<name>\w+)`\]"
                 r"(?:\[(?P<target>[\w.]+)\]|\((?P<page>[\w/.-]+\.md)\)) \|")


def _directives():
    """Module paths rendered by a `::: path` directive, by API page."""
    return {p.name: re.findall(r"^::: ([\w.]+)\s*$", p.read_text(), flags=re.M)
            for p in sorted(API.glob("*.md"))}


def _rendered(module, attr) -> bool:
    """Whether mkdocstrings renders `module.attr` on the module's page: griffe's notion of a
    public member (in `__all__` if the module has one, else defined there and not private)."""
    if attr.startswith("_"):
        return False
    if hasattr(module, "__all__"):
        return attr in module.__all__
    obj = getattr(module, attr)
    return getattr(obj, "__module__", module.__name__) == module.__name__


def test_every_public_module_has_a_page():
    documented = {path for paths in _directives().values() for path in paths}
    expected = [m for m in PUBLIC_MODULES if importlib.util.find_spec(m) is not None]
    missing = [m for m in expected if m not in documented]
    assert not missing, f"no API page renders {missing}"


def test_every_name_in_all_appears_in_the_api_pages():
    index = (API / "index.md").read_text()
    rows = {m["name"]: m for m in map(ROW.match, index.splitlines()) if m}
    documented = {path for paths in _directives().values() for path in paths}
    problems = []
    for name in fj.__all__:
        if name == "__version__":
            if "`__version__`" not in index:
                problems.append(f"{name}: not in api/index.md")
            continue
        row = rows.get(name)
        if row is None:
            problems.append(f"{name}: no row in api/index.md")
            continue
        obj = getattr(fj, name)
        if inspect.ismodule(obj):
            page = API / (row["page"] or "")
            if row["page"] is None or f"::: {obj.__name__}" not in page.read_text():
                problems.append(f"{name}: its row does not link the page rendering {obj.__name__}")
            continue
        module_path, _, attr = (row["target"] or "").rpartition(".")
        if module_path not in documented:
            problems.append(f"{name}: {row['target']} is not on a rendered module page")
            continue
        module = importlib.import_module(module_path)
        if getattr(module, attr, None) is not obj or not _rendered(module, attr):
            problems.append(f"{name}: {row['target']} is not fj.{name} as rendered there")
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_mkdocs_build_strict(tmp_path):
    """The site builds with `--strict` (every cross-reference in the pages and docstrings
    resolves), renders the notebooks without running them, and its inventory holds every
    object of `flapjax.__all__`."""
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python",
                   "mkdocs_jupyter"):
        pytest.importorskip(module, reason="the docs extra is not installed")
    from mkdocstrings import Inventory

    site = tmp_path / "site"
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        html = (site / "notebooks" / nb.stem / "index.html").read_text()
        assert "jupyter-wrapper" in html
    assert 'class="arithmatex"' in (site / "model" / "index.html").read_text()
    with open(site / "objects.inv", "rb") as f:
        inventory = Inventory.parse_sphinx(f)
    index = (API / "index.md").read_text()
    targets = [m["target"] for m in map(ROW.match, index.splitlines()) if m and m["target"]]
    missing = [t for t in targets if t not in inventory]
    assert not missing, f"not in the built site's inventory: {missing}"


def _python_blocks(path):
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.M | re.S)


@pytest.mark.slow
@pytest.mark.parametrize("page", ["README.md", "docs/index.md"])
def test_quick_start_runs(page, tmp_path, monkeypatch):
    """The quick-start code of the README and of the docs' home page runs as printed."""
    blocks = _python_blocks(ROOT / page)
    assert blocks
    monkeypatch.chdir(tmp_path)  # the examples write results.nc
    namespace = {}
    for block in blocks:
        exec(compile(block, page, "exec"), namespace)
    assert namespace["ds"]["strain_pp"].sel(order=3, gauge="gauge").shape == (101, 31)
