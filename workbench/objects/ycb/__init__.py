"""The built-in object set's generator: objects_ycb/ (`catalog.json`, `meshes/`, `urdf/`) from its source table.

`sources` is the table (one row per object, the reference's numbers), `shapes` the YCB-style surfaces of the
objects whose real shape is not a primitive (`surfaces`: star-shaped, `swept`: cans and the cup), `geometry` an
object's visual mesh, mass properties and collision elements, and `generate` writes the files
(`python objects_ycb/generate.py [--out DIR]`). Reading the object set is `workbench.objects.catalog`'s.
"""
