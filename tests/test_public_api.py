"""The public API is a contract (issue 17): every name that `jaxrod` exported before the package was laid
out in subpackages is still exported, with a compatible signature, and so is every public name of the
public modules `jaxrod.io`, `jaxrod.presets`, … `jaxrod.scene`.

`public_api.json` was recorded from the release before the layout change (commit 4720a30) by
`inspect.signature`: for each name its parameters (name, kind, whether it has a default). A signature is
compatible when the recorded parameters come first, unchanged, and any new parameter has a default.
"""

import importlib
import inspect
import json
from pathlib import Path

import pytest

import jaxrod

API = json.loads((Path(__file__).parent / "public_api.json").read_text())


def _params(obj):
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    return [[p.name, p.kind.name, p.default is not inspect.Parameter.empty] for p in sig.parameters.values()]


def _compatible(old, new) -> bool:
    if old is None:
        return True
    if new is None or new[: len(old)] != old:
        return False
    return all(has_default or kind == "VAR_KEYWORD" for _, kind, has_default in new[len(old) :])


@pytest.mark.parametrize("name", sorted(API["names"]))
def test_name_still_exported_with_a_compatible_signature(name):
    assert hasattr(jaxrod, name), f"jaxrod.{name} is no longer exported"
    new = _params(getattr(jaxrod, name))
    assert _compatible(API["names"][name], new), f"jaxrod.{name}: {API['names'][name]} -> {new}"


@pytest.mark.parametrize("module", sorted(API["modules"]))
def test_public_module_importable_with_its_names(module):
    mod = importlib.import_module(f"jaxrod.{module}")
    assert getattr(jaxrod, module) is mod  # one module under both names (monkeypatching reaches both)
    for name, old in API["modules"][module].items():
        assert hasattr(mod, name), f"jaxrod.{module}.{name} is gone"
        assert _compatible(old, _params(getattr(mod, name))), f"jaxrod.{module}.{name} changed signature"


def test_every_exported_name_has_a_docstring():
    public = [n for n in dir(jaxrod) if not n.startswith("_")]
    missing = [n for n in public if callable(getattr(jaxrod, n)) and not inspect.getdoc(getattr(jaxrod, n))]
    assert not missing, f"undocumented public names: {missing}"
