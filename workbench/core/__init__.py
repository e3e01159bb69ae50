"""The base layer: errors, paths, atomic writes, seeds, and the numerics and PyBullet binding that must give the
same bits everywhere. It imports nothing else of the workbench."""
