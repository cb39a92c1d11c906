"""Package names imported on first use (PEP 562), so that importing a package costs only what is used."""

from importlib import import_module


def first_use(package: str, where: dict[str, str], namespace: dict):
    """A module ``__getattr__`` for ``package``: ``name`` is imported from the module ``where[name]``
    (relative to the package) when it is first asked for, and kept in ``namespace``."""
    def __getattr__(name: str):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(where[name], package), name)
        namespace[name] = value
        return value
    return __getattr__
