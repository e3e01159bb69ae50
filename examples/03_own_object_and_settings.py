"""Your own object and your own settings: make a mesh, add it to a user catalog, run trials with a config file.

Shows `add_mesh_object` (what `workbench objects add` does), the derived size and grasp width, a TOML settings
file (what `--config` reads) and `run_trial` with both. The mesh is a 45 x 60 x 80 mm box made with trimesh, as
an STL in millimetres; any mesh trimesh reads works the same way.
Run: python examples/03_own_object_and_settings.py [FOLDER] [TRIALS]
"""

import sys
import tempfile
from pathlib import Path

import trimesh

from workbench.protocol import settings
from workbench.objects.mesh import describe
from workbench.objects.catalog import add_mesh_object
from workbench.protocol.trial import run_trial


def main(argv: list[str]) -> int:
    folder = Path(argv[0]) if argv else Path(tempfile.mkdtemp(prefix="workbench-own-object-"))
    trials = int(argv[1]) if len(argv) > 1 else 3
    mesh = folder / "box.stl"
    folder.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=(45.0, 60.0, 80.0)).export(mesh)
    spec, geometry, catalog = add_mesh_object(folder / "objects", key="my_box", mesh=mesh, mass_kg=0.08,
                                              softness="compliant", scale=0.001)
    print(describe(spec, geometry))
    toml = folder / "gentle.toml"
    toml.write_text(f'catalog = "{catalog}"\n\n[protocol]\ngrip_squeeze_n = 4.5\n')
    config = settings.load(toml)
    ok = 0
    for seed in range(trials):
        result = run_trial("my_box", "stabilized", seed, config=config)
        ok += result.ok
        print(f"seed {seed}: {result.status} {result.message}".rstrip())
    print(f"{ok}/{trials} ok with grip_squeeze_n = {config.protocol.grip_squeeze_n} N, objects from {catalog}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
