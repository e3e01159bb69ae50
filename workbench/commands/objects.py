"""`workbench objects`: print the object catalog; `objects add` adds an object from a mesh."""

from workbench.objects.catalog import configure_objects as configure, run_objects as run

__all__ = ["configure", "run"]
