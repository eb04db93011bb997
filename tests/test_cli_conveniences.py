"""`flapjax --version`, `flapjax presets`, `flapjax config`, the examples ending every --help, and
the exit codes of the error hierarchy (issue 16, item 8). Cheap: no solves."""

from __future__ import annotations

import json
import shlex

import jax
import numpy as np
import pytest

import flapjax as fj
from flapjax import cli
from flapjax.config import CONFIGS, DESCRIPTIONS, build_model, load_config, validate
from flapjax.errors import InputError, SolveError


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"flapjax {fj.__version__}"


def test_presets_text_and_json(capsys):
    assert cli.main(["presets"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(CONFIGS)
    for line, name in zip(lines, CONFIGS, strict=True):
        first, rest = line.split(None, 1)
        assert first == name and rest.strip() == DESCRIPTIONS[name]
    assert cli.main(["presets", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == list(CONFIGS)
    assert all(isinstance(v, str) and v and "\n" not in v for v in out.values())


def _leaves(model):
    return [np.asarray(x) for x in jax.tree_util.tree_leaves(model)
            if hasattr(x, "shape")]


def _plate(name) -> bool:
    return CONFIGS[name]()["modes"].get("source") == "plate"


# the plate presets' models take 3-6 s each to build twice: those run in CI's slow set
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if _plate(n) else n
                                  for n in CONFIGS])
def test_config_prints_toml_that_loads_back(name, tmp_path, capsys):
    assert cli.main(["config", name]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"# flapjax {fj.__version__}: config {name}\n")
    path = tmp_path / "wing.toml"
    path.write_text(text)
    loaded = load_config(path)
    assert validate(loaded) == validate(CONFIGS[name]())
    # the model built from the printed file is the preset's model, leaf for leaf
    a, b = _leaves(build_model(loaded)), _leaves(build_model(CONFIGS[name]()))
    assert len(a) == len(b) > 0
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_config_set_and_bad_input(tmp_path, capsys):
    assert cli.main(["config", "schwab2019-air", "--set", "aero.C=2.5",
                     "--set", "kinematics.frequency_hz=12"]) == 0
    path = tmp_path / "w.toml"
    path.write_text(capsys.readouterr().out)
    cfg = load_config(path)
    assert cfg["aero"]["C"] == 2.5 and cfg["kinematics"]["frequency_hz"] == 12
    # the printed file is itself a CONFIG: printing it again gives the same settings
    assert cli.main(["config", str(path)]) == 0
    again = tmp_path / "w2.toml"
    again.write_text(capsys.readouterr().out)
    assert load_config(again) == cfg
    for argv in (["config", "no-such-wing"], ["config", "schwab2019-air", "--set", "aero.nope=1"],
                 ["config", "schwab2019-air", "--set", "wing.mass=-1"]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and err[0].startswith("flapjax: error: ")


def _commands():
    parser = cli._parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return parser, sub.choices


def test_every_help_ends_with_an_example_that_parses(capsys):
    parser, choices = _commands()
    assert set(cli.EXAMPLES) == set(choices) | {"flapjax"}
    for name in ["flapjax", *choices]:
        argv = ["--help"] if name == "flapjax" else [name, "--help"]
        with pytest.raises(SystemExit):
            cli.main(argv)
        help_text = capsys.readouterr().out.rstrip()
        assert help_text.endswith(cli.EXAMPLES[name].rstrip()), name
        # each example line is a valid command line (joined continuations, no redirection)
        text = cli.EXAMPLES[name].replace("\\\n", " ")
        examples = [ln.split("#")[0].split(">")[0] for ln in text.splitlines()
                    if ln.startswith("  flapjax ")]
        assert examples, name
        assert name == "flapjax" or shlex.split(examples[0])[1] == name
        for line in examples:
            parser.parse_args(shlex.split(line)[1:])  # SystemExit (exit 2) on an unknown flag


@pytest.mark.parametrize("error, code", [(InputError("bad key x = 1"), 2),
                                         (SolveError("no periodic orbit\nat 10 Hz"), 1),
                                         (fj.ConfigError("old name"), 2)])
def test_error_hierarchy_sets_exit_code(monkeypatch, capsys, error, code):
    def boom(args):
        raise error

    monkeypatch.setattr(cli, "_presets", boom)
    assert cli.main(["presets"]) == code
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0] == "flapjax: error: " + "; ".join(str(error).splitlines())


def test_other_exceptions_are_not_swallowed(monkeypatch):
    def bug(args):
        raise ZeroDivisionError

    monkeypatch.setattr(cli, "_presets", bug)
    with pytest.raises(ZeroDivisionError):
        cli.main(["presets"])
