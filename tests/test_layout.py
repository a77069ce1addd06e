"""The package's layout: every module in a tier, imports only downward, none sideways."""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import vislandmark as vl

PACKAGE = Path(vl.__file__).parent

TIERS = [
    {
        "_validate",
        "_yamlfile",
        "_resources",
        "_pchip",
        "_engine",
        "_progress",
        "_gray",
        "_stats",
        "_lazy",
        "_kernels",
    },
    {"targets"},
    {"extraction"},
    {"matching"},
    {"recognition"},
    {"pose"},
    {"tracking"},
    {"mapping"},
    {"sources"},
    {"synth"},
    {"calibration", "teach", "viz"},
    {"apps"},
    {"cli"},
]
"""The tiers from the bottom up: a module imports from its own package, the helpers' tier
(each helper only those of its tier it needs), or a lower tier; never from a higher tier, nor
from another package of its own tier."""

TOP_LEVEL_AS: dict[str, str] = {"_targettext": "targets", "_targettypes": "targets"}
"""Top-level modules that count as a package of a tier: the target file's text and the
target's types are the targets' (every application lives in ``apps``)."""

ALLOWED: set[tuple[str, str]] = set()
"""Imports that break the rules, each named: (module, package it imports). None."""

FORBIDDEN = {("synth", "sources")}
"""Packages that may not import one another although their tiers allow it: the simulator makes
frames, the sources read them."""


def _tier(top: str) -> int:
    top = TOP_LEVEL_AS.get(top, top)
    for i, names in enumerate(TIERS):
        if top in names:
            return i
    raise AssertionError(f"{top} is in no tier of the test's list")


def _imports(rel: tuple[str, ...], text: str):
    """The top-level packages or modules of ``vislandmark`` that the module ``rel`` (its path
    in the package, without ``.py``) imports, its source being ``text``."""
    for node in ast.walk(ast.parse(text)):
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
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
            for name in names:
                parts = (name or "").split(".")
                if parts[0] == "vislandmark" and len(parts) > 1:
                    yield parts[1]


def _modules():
    """(path in the package without ``.py``, source) of every module but the package's own
    ``__init__``."""
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).with_suffix("").parts
        if rel != ("__init__",):
            yield rel, path.read_text()


def _wrong_imports(modules) -> list[str]:
    wrong = []
    for rel, text in modules:
        own = TOP_LEVEL_AS.get(rel[0], rel[0])
        name = "/".join(rel)
        for top in _imports(rel, text):
            top = TOP_LEVEL_AS.get(top, top)
            if top in ("__init__", "") or top == own or (name, top) in ALLOWED:
                continue
            mine, theirs = _tier(own), _tier(top)
            if theirs > mine:
                wrong.append(f"{name} imports {top}, a higher tier")
            elif theirs == mine and mine != 0:
                wrong.append(f"{name} imports {top}, beside it in its tier")
            elif (own, top) in FORBIDDEN:
                wrong.append(f"{name} imports {top}")
    return wrong


def _imported_paths(rel: tuple[str, ...], node: ast.AST):
    """The dotted paths in ``vislandmark`` (without it) that one import statement of the
    module ``rel`` names: the module and the name for ``from M import name``, the module for
    ``import M``."""
    if isinstance(node, ast.ImportFrom):
        if node.level:
            package = rel[:-1]
            if node.level - 1 > len(package):
                return
            base = list(package[: len(package) - (node.level - 1)])
        elif (node.module or "").split(".")[0] == "vislandmark":
            base = []
        else:
            return
        parts = base + [p for p in (node.module or "").split(".") if p]
        if not node.level:
            parts = parts[1:]
        for alias in node.names:
            yield (*parts, alias.name)
    elif isinstance(node, ast.Import):
        for alias in node.names:
            parts = alias.name.split(".")
            if parts[0] == "vislandmark" and len(parts) > 1:
                yield tuple(parts[1:])


def _private_imports(modules) -> list[str]:
    """Imports of a module or name that another package keeps private: a part of the path
    after the package's own name that starts with ``_`` (the helpers at the bottom, such as
    ``_validate``, are modules of their own, importable by all; their private names are
    not)."""
    wrong = []
    for rel, text in modules:
        for node in ast.walk(ast.parse(text)):
            for path in _imported_paths(rel, node):
                if not path or path[0] == rel[0]:
                    continue
                private = [p for p in path[1:] if p.startswith("_") and p != "__init__"]
                if private:
                    wrong.append(f"{'/'.join(rel)} imports {'.'.join(path)}, private to {path[0]}")
    return wrong


def test_no_module_imports_what_another_package_keeps_private():
    wrong = _private_imports(_modules())
    assert not wrong, wrong


def test_a_private_import_from_another_package_is_caught():
    """The check itself: a private module or name of another package fails, in every form of
    import; the package's own private modules and the helpers' public names pass."""
    modules = [
        (("matching", "a"), "from ..extraction._kernels import first_at\n"),
        (("matching", "b"), "from ..extraction.edges import _extract\n"),
        (("matching", "c"), "from ..extraction import _kernels\n"),
        (("pose", "d"), "import vislandmark.recognition._kernels\n"),
        (("pose", "e"), "def f():\n    from vislandmark.mapping.graph import _result\n"),
        (("viz", "f"), "from .._engine import _say\n"),
        (
            ("extraction", "ok"),
            "from ._kernels import lookup\nfrom .edges import _extract\n"
            "from .._engine import jit\nfrom .. import _validate\nimport numpy._core\n",
        ),
        (("cli", "ok"), "from ._options import add_out\n"),
    ]
    assert _private_imports(modules) == [
        "matching/a imports extraction._kernels.first_at, private to extraction",
        "matching/b imports extraction.edges._extract, private to extraction",
        "matching/c imports extraction._kernels, private to extraction",
        "pose/d imports recognition._kernels, private to recognition",
        "pose/e imports mapping.graph._result, private to mapping",
        "viz/f imports _engine._say, private to _engine",
    ]


def test_a_module_imports_only_its_own_package_the_helpers_or_lower_tiers():
    wrong = _wrong_imports(_modules())
    assert not wrong, wrong


def test_every_package_and_top_level_module_is_in_a_tier():
    tops = {p.name if p.is_dir() else p.stem for p in PACKAGE.iterdir()}
    tops -= {"__init__", "__pycache__", "data", "py.typed"}
    for top in tops:
        _tier(top)


def test_a_sideways_or_upward_import_is_caught():
    """The check itself: calibration importing teach (one tier), sources importing the apps or
    extraction the recognition (a lower tier a higher one), synth importing sources fail."""
    modules = [
        (("calibration", "x"), "from ..teach import teach\n"),
        (("sources", "y"), "from ..apps.batch import run_batch\n"),
        (("extraction", "z"), "def f():\n    import vislandmark.recognition\n"),
        (("synth", "w"), "from ..sources import open_source\n"),
        (("viz", "v"), "from .. import teach\n"),
        (
            ("pose", "ok"),
            "from ..recognition import Detection\nfrom .._validate import check_int\n",
        ),
    ]
    assert _wrong_imports(modules) == [
        "calibration/x imports teach, beside it in its tier",
        "sources/y imports apps, a higher tier",
        "extraction/z imports recognition, a higher tier",
        "synth/w imports sources",
        "viz/v imports teach, beside it in its tier",
    ]


def test_every_name_in_all_is_there_and_unknown_names_raise():
    for name in vl.__all__:
        assert hasattr(vl, name), name
    with pytest.raises(AttributeError, match="no_such_name"):
        vl.no_such_name  # noqa: B018


REMOVED = [
    ("vislandmark", "MappedMark"),
    ("vislandmark", "chi2_quantile"),
    ("vislandmark", "predict_marks"),
    ("vislandmark.synth", "MappedMark"),
    ("vislandmark.cli", "read_image"),
    ("vislandmark.cli", "recognition_json"),
]
"""Names removed at 0.3 (CHANGELOG.md names what replaces each)."""


@pytest.mark.parametrize("module, name", REMOVED)
def test_a_removed_name_is_gone(module, name):
    assert not hasattr(importlib.import_module(module), name)


@pytest.mark.parametrize(
    "old", ["vislandmark.localize", "vislandmark.recognizer", "vislandmark.capture"]
)
def test_an_old_module_path_is_gone(old):
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(old)


def test_the_scene_has_no_map_marks_and_the_sources_no_read_image_file():
    assert not hasattr(vl.synth.Scene, "map_marks")
    assert "read_image_file" not in dir(importlib.import_module("vislandmark.sources"))


def test_import_vislandmark_loads_no_optional_package_and_no_simulator():
    code = (
        "import sys, vislandmark\n"
        "heavy = ('numba', 'rosbags', 'matplotlib', 'distributed', 'vislandmark.synth')\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy or m in heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_simulator_loads_on_first_use():
    code = "import vislandmark as vl\nprint(vl.synth.render_lab('lab').image.shape)\n"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(480, 512)"


def test_no_module_is_over_600_lines():
    long = {
        str(p.relative_to(PACKAGE)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > 600
    }
    assert not long, long
