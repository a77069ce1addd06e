"""The package's layout: old import paths still work and warn; no stage imports one above it."""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import vislandmark as vl
from vislandmark import _compat

PACKAGE = Path(vl.__file__).parent


@pytest.mark.parametrize("old, new", sorted(_compat.MOVED_MODULES.items()))
def test_an_old_module_path_imports_with_a_warning_naming_the_new_one(old, new):
    code = (
        "import warnings, importlib\n"
        "warnings.simplefilter('error')\n"
        f"try:\n    importlib.import_module({old!r})\n"
        "except DeprecationWarning as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert new in out.stdout and old in out.stdout


def test_an_old_module_path_gives_the_same_objects():
    with pytest.warns(DeprecationWarning, match="vislandmark.pose"):
        old = importlib.import_module("vislandmark.localize")
    assert old.MarkMap is vl.MarkMap and old.chi2_quantile is vl.pose.chi2_quantile
    with pytest.raises(AttributeError):
        old.no_such_name  # noqa: B018


@pytest.mark.parametrize("name, module", sorted(_compat.MOVED_NAMES.items()))
def test_a_name_dropped_from_all_is_still_reachable_with_a_warning(name, module):
    with pytest.warns(DeprecationWarning, match=f"{module}.{name}"):
        obj = getattr(vl, name)
    assert obj is getattr(importlib.import_module(module), name)
    assert name not in vl.__all__


def test_every_name_in_all_is_there_and_unknown_names_raise():
    for name in vl.__all__:
        assert hasattr(vl, name), name
    with pytest.raises(AttributeError, match="no_such_name"):
        vl.no_such_name  # noqa: B018


LAYERS = [
    {
        "_validate",
        "_yamlfile",
        "_resources",
        "_pchip",
        "_engine",
        "_compat",
        "_progress",
    },
    {"targets"},
    {"extraction"},
    {"matching"},
    {"recognition"},
    {"pose"},
    {"mapping"},
    {"sources", "batch", "calibration", "teach", "viz", "synth", "track"},
    {"cli"},
]


def _layer(top: str) -> int:
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    raise AssertionError(f"{top} is in no layer of the test's list")


def _imports(path: Path):
    rel = path.relative_to(PACKAGE).with_suffix("").parts
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = list(rel[: len(rel) - node.level])
            if node.module:
                yield (base + node.module.split("."))[0] if base else node.module.split(".")[0]
            elif base:
                yield base[0]
            else:
                for alias in node.names:
                    if (PACKAGE / alias.name).is_dir() or (PACKAGE / f"{alias.name}.py").exists():
                        yield alias.name


def test_a_module_imports_only_its_own_layer_or_those_below():
    wrong = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).with_suffix("").parts
        if rel == ("__init__",):
            continue
        own = _layer(rel[0])
        for top in _imports(path):
            if top in ("__init__", "") or top == rel[0]:
                continue
            if _layer(top) > own:
                wrong.append(f"{'/'.join(rel)} imports {top}")
    assert not wrong, wrong


def test_the_command_lines_old_helpers_warn_and_still_work(tmp_path):
    import cv2
    import numpy as np

    from vislandmark import cli

    frame = vl.synth.render_lab("lab").image
    cv2.imwrite(str(tmp_path / "f.png"), frame)
    with pytest.warns(DeprecationWarning, match="vislandmark.sources.read_image"):
        image = cli.read_image(tmp_path / "f.png", vl.LogTable.thesis())
    assert np.array_equal(image, frame)
    result = vl.Recognizer(vl.builtin_targets()).recognize(image)
    with pytest.warns(DeprecationWarning, match="Recognition.to_json"):
        assert cli.recognition_json("f.png", result, 1.0) == result.to_json("f.png", 1.0)


def test_no_module_is_over_700_lines():
    long = {
        str(p.relative_to(PACKAGE)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > 700
    }
    assert not long, long
