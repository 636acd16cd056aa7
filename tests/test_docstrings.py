"""Docstring coverage, in the spirit of python-control's docstrings test.

Every public name of every module (its ``__all__``), and every public method of a
public class, has a docstring; every parameter of a public function or method is
named in a numpydoc ``Parameters`` (or ``Attributes``/``Arguments``) section of its
own docstring, or of its class's docstring (arguments shared by the methods, as
:class:`~tripend_pin.model.CartPendulum` documents them once).
"""

import importlib
import inspect
import pkgutil
import re

import pytest

import tripend_pin

SKIP_PARAMS = {"self", "cls", "args", "kwargs"}


def _modules():
    names = ["tripend_pin"]
    for info in pkgutil.walk_packages(tripend_pin.__path__, "tripend_pin."):
        if not info.name.rsplit(".", 1)[-1].startswith("_"):
            names.append(info.name)
    return sorted(names)


def _documented_names(doc: str) -> set[str]:
    """Names that a numpydoc docstring documents as parameters (``name : type`` lines, ``a, b : type``)."""
    out = set()
    for line in doc.splitlines():
        m = re.match(r"^\s*([A-Za-z_*][\w*]*(?:\s*,\s*[A-Za-z_*][\w*]*)*)\s*:(?:\s|$)", line)
        if m:
            out.update(n.strip().lstrip("*") for n in m.group(1).split(","))
    return out


def _public_objects():
    seen = set()
    for name in _modules():
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", []):
            obj = getattr(mod, attr, None)
            if obj is None or inspect.ismodule(obj) or id(obj) in seen:
                continue
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if getattr(obj, "__module__", "").split(".")[0] != "tripend_pin":
                continue
            seen.add(id(obj))
            yield f"{obj.__module__}.{obj.__qualname__}", obj, None
            if inspect.isclass(obj):
                for mname, member in vars(obj).items():
                    if mname.startswith("_") and mname not in ("__call__",):
                        continue
                    if isinstance(member, (staticmethod, classmethod)):
                        member = member.__func__
                    if inspect.isfunction(member) or isinstance(member, property):
                        yield f"{obj.__module__}.{obj.__qualname__}.{mname}", member, obj


OBJECTS = list(_public_objects())


@pytest.mark.parametrize("qualname,obj,owner", OBJECTS, ids=[o[0] for o in OBJECTS])
def test_public_object_is_documented(qualname, obj, owner):
    doc = inspect.getdoc(obj.fget if isinstance(obj, property) else obj)
    if not doc and owner is not None and inspect.isfunction(obj):
        # a method that overrides a documented one of a base class inherits its docstring
        for base in owner.__mro__[1:]:
            doc = inspect.getdoc(getattr(base, obj.__name__, None))
            if doc:
                break
    assert doc, f"{qualname} has no docstring"
    if isinstance(obj, property) or (inspect.isclass(obj) and _is_dataclass_like(obj)):
        return
    func = obj.__init__ if inspect.isclass(obj) else obj
    if inspect.isclass(obj) and func is object.__init__:
        return
    try:
        params = [p for p in inspect.signature(func).parameters if p not in SKIP_PARAMS]
    except (TypeError, ValueError):
        return
    if not params:
        return
    documented = _documented_names(doc)
    if inspect.isclass(obj):
        documented |= _documented_names(inspect.getdoc(obj.__init__) or "")
    if owner is not None:
        documented |= _documented_names(inspect.getdoc(owner) or "")
    missing = [p for p in params if p not in documented]
    assert not missing, f"{qualname}: parameters {missing} are not documented (numpydoc 'name : type' lines)"


def _is_dataclass_like(cls) -> bool:
    """Dataclasses and NamedTuples document their fields as Attributes; checked by name below."""
    import dataclasses

    if dataclasses.is_dataclass(cls):
        fields = [f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")]
        documented = _documented_names(inspect.getdoc(cls) or "")
        missing = [f for f in fields if f not in documented]
        assert not missing, f"{cls.__qualname__}: fields {missing} are not documented as Attributes"
        return True
    return False
