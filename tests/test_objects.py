"""The object set: catalog contents and validation, loading into PyBullet, geometry, regeneration."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from conftest import collision_extent
from workbench.core import paths
from workbench.commands.cli import main as cli_main
from workbench.core.errors import CatalogError, ConfigError, SimulationError, UnknownObjectError
from workbench.objects.catalog import (
    SHAPES, SOFTNESS, Catalog, ObjectSpec, load_catalog, load_object, object_pose, set_object_pose,
)
from workbench.objects.ycb.geometry import _compound_mass_properties
from workbench.objects.ycb.sources import MATERIALS, Element

CATALOG = load_catalog()
SPECS = list(CATALOG)
GRAVITY_M_S2 = 9.81
TIMESTEP_S = 1e-3


@pytest.fixture(scope="module")
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _fresh_world(cid: int, *, plane: bool) -> int | None:
    p.resetSimulation(physicsClientId=cid)
    p.setTimeStep(TIMESTEP_S, physicsClientId=cid)
    p.setGravity(0, 0, -GRAVITY_M_S2 if plane else 0.0, physicsClientId=cid)
    if not plane:
        return None
    shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
    return p.createMultiBody(0, shape, physicsClientId=cid)


def _expected_extents_m(spec: ObjectSpec) -> tuple[float, float, float]:
    d = spec.dims_m
    if spec.shape == "sphere":
        return d[0], d[0], d[0]
    if spec.shape in ("cylinder", "cup"):
        return d[0], d[0], d[1]
    return d[0], d[1], d[2]


# --- catalog contents ---------------------------------------------------------------------------------------

def test_thirty_objects_twenty_one_ycb():
    assert len(CATALOG) == 30
    assert sum(s.is_ycb for s in CATALOG) == 21
    assert len(set(CATALOG.keys)) == 30
    assert all((s.ycb_id is not None) == s.is_ycb for s in CATALOG)
    assert {s.shape for s in CATALOG} <= set(SHAPES) and {s.softness for s in CATALOG} <= set(SOFTNESS)


def test_pinch_widths_fit_the_hand_aperture():
    widths_mm = [s.grasp_width_m * 1000 for s in CATALOG]
    assert all(20.0 <= w <= 80.0 for w in widths_mm), widths_mm


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.key)
def test_files_exist_and_urdf_agrees_with_catalog(spec: ObjectSpec):
    assert spec.mesh_path.is_file() and spec.urdf_path.is_file()
    root = ET.parse(spec.urdf_path).getroot()
    for mesh in root.iter("mesh"):
        assert (spec.urdf_path.parent / mesh.get("filename")).is_file(), mesh.get("filename")
    inertial = root.find("link/inertial")
    assert float(inertial.find("mass").get("value")) == pytest.approx(spec.mass_kg, rel=1e-9)
    i = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
    tensor = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]])
    principal = np.linalg.eigvalsh(tensor)
    assert principal.min() > 0 and 2 * principal.max() <= principal.sum() * (1 + 1e-9)  # triangle inequality
    # Inertia of a uniform body: between a point mass at the centre and all mass on a sphere of half the
    # largest dimension, so a unit slip (g vs kg, mm vs m) cannot pass.
    r_max = max(_expected_extents_m(spec)) / 2
    assert principal.max() < spec.mass_kg * r_max ** 2


def test_damping_follows_the_documented_formula():
    # README, "Softness model": d = 2 * zeta * sqrt(k_series * m), zeta = 1, k_series = k (+) 8000 N/m.
    for s in CATALOG:
        k_series = 1.0 / (1.0 / s.contact_stiffness_n_per_m + 1.0 / 8000.0)
        assert s.contact_damping_n_s_per_m == pytest.approx(2.0 * math.sqrt(k_series * s.mass_kg), rel=1e-3), s.key
    # Stiffness: an object's own measured material where the generator lists one, else the reference's class rule.
    for s in CATALOG:
        if s.key in MATERIALS:
            assert s.contact_stiffness_n_per_m == MATERIALS[s.key].stiffness_n_per_m, s.key
            assert MATERIALS[s.key].source in s.notes, s.key  # the source is named in the catalog
        elif s.softness == "hard":
            assert s.contact_stiffness_n_per_m == 2.0e5, s.key


# --- PyBullet -----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.key)
def test_loads_and_rests_on_a_plane(client: int, spec: ObjectSpec):
    plane = _fresh_world(client, plane=True)
    body = load_object(client, spec, position_m=(0.0, 0.0, 0.5))
    info = p.getDynamicsInfo(body, -1, physicsClientId=client)
    assert info[0] == pytest.approx(spec.mass_kg, rel=1e-9)
    assert info[1] == pytest.approx(spec.friction)
    assert info[6] == pytest.approx(spec.rolling_friction) and info[7] == pytest.approx(spec.spinning_friction)
    assert info[8] == pytest.approx(spec.contact_damping_n_s_per_m)
    assert info[9] == pytest.approx(spec.contact_stiffness_n_per_m)

    bottom, _ = collision_extent(client, body, 2)
    start = (0.0, 0.0, 0.5 - bottom + 0.0005)  # 0.5 mm above the plane
    p.removeBody(body, physicsClientId=client)
    body = load_object(client, spec, position_m=start)
    for _ in range(500):
        p.stepSimulation(physicsClientId=client)
    pos, orn = object_pose(client, body)
    lin, ang = p.getBaseVelocity(body, physicsClientId=client)
    state = np.concatenate([pos, orn, lin, ang])
    assert np.all(np.isfinite(state)), state
    assert np.linalg.norm(lin) < 0.05 and np.linalg.norm(ang) < 1.0, (lin, ang)
    assert np.linalg.norm(np.subtract(pos, start)) < 0.01, pos
    weight_sink_m = spec.mass_kg * GRAVITY_M_S2 / spec.contact_stiffness_n_per_m
    depth = min(c[8] for c in p.getClosestPoints(body, plane, 0.01, physicsClientId=client))
    assert depth > -(weight_sink_m + 0.0005), depth


@pytest.mark.parametrize("key", ["soft_soccer_ball", "stress_ball", "plush_toy"])
def test_resting_sink_is_weight_over_stiffness(client: int, key: str):
    # One contact point, one spring: an object on its pole sinks m g / k (Bullet's stiffness is per contact).
    spec = CATALOG[key]
    _fresh_world(client, plane=True)
    half_height = _expected_extents_m(spec)[2] / 2
    body = load_object(client, spec, position_m=(0, 0, half_height))
    for _ in range(1000):
        p.stepSimulation(physicsClientId=client)
    assert len(p.getContactPoints(body, physicsClientId=client)) == 1
    sink = half_height - object_pose(client, body)[0][2]
    expected = spec.mass_kg * GRAVITY_M_S2 / spec.contact_stiffness_n_per_m
    assert expected > 2e-4
    assert sink == pytest.approx(expected, rel=0.1, abs=3e-5)


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.key)
def test_collision_extent_matches_dims_and_grasp_width(client: int, spec: ObjectSpec):
    _fresh_world(client, plane=False)
    body = load_object(client, spec, fixed_base=True)
    extents = [collision_extent(client, body, axis) for axis in range(3)]
    lo_x, hi_x = extents[0]
    assert hi_x - lo_x == pytest.approx(spec.grasp_width_m, abs=0.002)
    for (lo, hi), expected in zip(extents, _expected_extents_m(spec)):
        assert hi - lo == pytest.approx(expected, abs=0.002)
        assert (hi + lo) / 2 == pytest.approx(0.0, abs=0.001)  # origin at the geometric centre


def test_object_pose_is_the_object_frame_not_the_inertial_frame(client: int):
    _fresh_world(client, plane=False)
    duck = CATALOG["rubber_duck"]  # centre of mass off the origin and principal axes rotated
    pose = ((0.1, -0.2, 0.3), tuple(p.getQuaternionFromEuler([0.3, -0.2, 1.0])))
    body = load_object(client, duck, position_m=pose[0], orientation_xyzw=pose[1])
    com, _ = p.getBasePositionAndOrientation(body, physicsClientId=client)
    assert np.linalg.norm(np.subtract(com, pose[0])) > 0.005
    pos, orn = object_pose(client, body)
    np.testing.assert_allclose(pos, pose[0], atol=1e-6)
    assert abs(np.dot(orn, pose[1])) == pytest.approx(1.0, abs=1e-6)
    moved = ((-0.05, 0.02, 0.1), tuple(p.getQuaternionFromEuler([-1.0, 0.4, 0.2])))
    set_object_pose(client, body, position_m=moved[0], orientation_xyzw=moved[1])
    pos, orn = object_pose(client, body)
    np.testing.assert_allclose(pos, moved[0], atol=1e-6)
    assert abs(np.dot(orn, moved[1])) == pytest.approx(1.0, abs=1e-6)


def test_stale_urdf_mass_is_refused(client: int, tmp_path: Path):
    entry = _entry_dict(CATALOG["apple"])
    entry["mass_kg"] = 0.5
    path = _write_catalog(tmp_path, [entry])
    _fresh_world(client, plane=False)
    with pytest.raises(SimulationError, match=r"apple.*0\.068.*0\.5.*generate\.py"):
        load_object(client, load_catalog(path)["apple"])


# --- validation ---------------------------------------------------------------------------------------------

def _entry_dict(spec: ObjectSpec) -> dict:
    raw = next(e for e in json.loads(paths.CATALOG.read_text())["objects"] if e["key"] == spec.key)
    raw = copy.deepcopy(raw)
    raw["mesh"], raw["urdf"] = str(spec.mesh_path), str(spec.urdf_path)  # absolute: the copy lives elsewhere
    return raw


def _write_catalog(tmp_path: Path, entries: list[dict]) -> Path:
    path = tmp_path / "catalog.json"
    path.write_text(json.dumps({"format": 1, "objects": entries}, indent=2))
    return path


def test_a_valid_copy_loads(tmp_path: Path):
    path = _write_catalog(tmp_path, [_entry_dict(CATALOG["apple"]), _entry_dict(CATALOG["sponge"])])
    catalog = load_catalog(path)
    assert catalog.keys == ("apple", "sponge") and catalog["sponge"] == CATALOG["sponge"]


def _set(field, value):
    def mutate(entries):
        entries[0][field] = value
    return mutate


def _delete(field):
    def mutate(entries):
        del entries[0][field]
    return mutate


def _duplicate(entries):
    entries[1]["key"] = entries[0]["key"]


BAD_ENTRIES = [
    # (mutation, object key named in the message, field, words expected in the message)
    (_delete("mass_kg"), "apple", "mass_kg", "missing field"),
    (_delete("key"), "#0", "key", "missing field"),
    (_set("mass_kg", "heavy"), "apple", "mass_kg", "finite number"),
    (_set("mass_kg", True), "apple", "mass_kg", "finite number"),
    (_set("mass_kg", float("nan")), "apple", "mass_kg", "finite number"),
    (_set("name", 7), "apple", "name", "string"),
    (_set("dims_m", 0.075), "apple", "dims_m", "list"),
    (_set("mass_kg", 0.0), "apple", "mass_kg", "positive"),
    (_set("mass_kg", -0.1), "apple", "mass_kg", "positive"),
    (_set("dims_m", [-0.075]), "apple", "dims_m", "positive"),
    (_set("grasp_width_m", 0), "apple", "grasp_width_m", "positive"),
    (_set("dims_m", [0.075, 0.075]), "apple", "dims_m", "shape 'mesh' takes 3 numbers"),
    (_set("friction", 5.5), "apple", "friction", "[0, 5]"),
    (_set("friction", -0.1), "apple", "friction", "[0, 5]"),
    (_set("spinning_friction", 7), "apple", "spinning_friction", "[0, 5]"),
    (_set("shape", "torus"), "apple", "shape", "valid: sphere, ellipsoid, cylinder, box, cup, compound"),
    (_set("softness", "squishy"), "apple", "softness", "valid: hard, compliant, soft"),
    (_set("source", "ikea"), "apple", "source", "valid: ycb, extra"),
    (_set("ycb_id", None), "apple", "ycb_id", "YCB id"),
    (_set("key", "Apple Pie"), "Apple Pie", "key", "lower-case"),
    (_set("mass_g", 68), "apple", "mass_g", "unknown field"),
    (_duplicate, "apple", "key", "duplicate key"),
    (_set("mesh", "/nonexistent/apple.obj"), "apple", "mesh", "file not found"),
    (_set("urdf", "no_such.urdf"), "apple", "urdf", "file not found"),
]


@pytest.mark.parametrize("mutate, obj, field, words", BAD_ENTRIES,
                         ids=[f"{b[2]}-{b[3]}" for b in BAD_ENTRIES])
def test_bad_entry_names_file_object_and_field(tmp_path: Path, mutate, obj, field, words):
    entries = [_entry_dict(CATALOG["apple"]), _entry_dict(CATALOG["sponge"])]
    mutate(entries)
    path = _write_catalog(tmp_path, entries)
    with pytest.raises(CatalogError) as err:
        load_catalog(path)
    message = str(err.value)
    assert str(path) in message and f"object {obj!r}" in message and f"field {field!r}" in message, message
    assert words in message, message


def test_bad_json_names_file_and_line(tmp_path: Path):
    path = tmp_path / "catalog.json"
    path.write_text('{\n  "format": 1,\n  "objects": [\n    {"key": "apple",}\n  ]\n}\n')
    with pytest.raises(CatalogError, match=rf"{path}.*line 4"):
        load_catalog(path)


@pytest.mark.parametrize("text, words", [
    ("[]", "expected a JSON object"),
    ('{"format": 2, "objects": []}', "expected format 1"),
    ('{"format": 1, "objects": []}', "non-empty list"),
])
def test_bad_top_level(tmp_path: Path, text: str, words: str):
    path = tmp_path / "catalog.json"
    path.write_text(text)
    with pytest.raises(CatalogError, match=words):
        load_catalog(path)


def test_missing_catalog_file(tmp_path: Path):
    with pytest.raises(CatalogError, match="not found"):
        load_catalog(tmp_path / "nope.json")


# --- access ---------------------------------------------------------------------------------------------------

def test_unknown_key_lists_known_keys():
    with pytest.raises(UnknownObjectError) as err:
        CATALOG["tenis_ball"]
    message = str(err.value)
    assert message.startswith("unknown object 'tenis_ball'; known: ")
    assert all(k in message for k in CATALOG.keys)
    assert isinstance(err.value, KeyError)


def test_select():
    assert len(CATALOG.select("all")) == 30
    assert [s.source for s in CATALOG.select("ycb")] == ["ycb"] * 21
    assert [s.source for s in CATALOG.select("extra")] == ["extra"] * 9
    assert [s.key for s in CATALOG.select(" tennis_ball, apple ")] == ["tennis_ball", "apple"]
    with pytest.raises(UnknownObjectError, match="known: apple"):
        CATALOG.select("apple,banana")
    with pytest.raises(ConfigError, match="repeated"):
        CATALOG.select("apple,apple")
    with pytest.raises(ConfigError):
        CATALOG.select("apple,,sponge")


def test_catalog_is_ordered_and_immutable():
    assert [s.key for s in CATALOG] == list(CATALOG.keys) and "apple" in CATALOG and "banana" not in CATALOG
    with pytest.raises(AttributeError):
        CATALOG["apple"].mass_kg = 1.0  # frozen dataclass
    assert load_catalog() is CATALOG  # the default catalog is read once
    assert isinstance(CATALOG, Catalog)


def test_to_frame():
    frame = CATALOG.to_frame()
    assert len(frame) == 30 and list(frame["key"]) == list(CATALOG.keys)
    assert frame["mass_kg"].dtype == float and frame["is_ycb"].sum() == 21
    assert frame.set_index("key").loc["sponge", "grasp_width_m"] == pytest.approx(0.072)


def test_cli_json_lists_thirty_objects(capsys):
    assert cli_main(["objects", "--json"]) == 0
    entries = json.loads(capsys.readouterr().out)
    assert len(entries) == 30 and [e["key"] for e in entries] == list(CATALOG.keys)
    assert entries[0]["mass_kg"] == CATALOG[entries[0]["key"]].mass_kg


def test_cli_table(capsys):
    assert cli_main(["objects", "--select", "ycb"]) == 0
    out = capsys.readouterr().out
    assert "pinch mm" in out and "tennis_ball" in out and "plush_toy" not in out
    assert cli_main(["objects", "--select", "banana"]) == 2
    assert "unknown object 'banana'" in capsys.readouterr().err


# --- generator ------------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_regenerating_reproduces_the_committed_files(tmp_path: Path):
    result = subprocess.run([sys.executable, str(paths.OBJECTS_DIR / "generate.py"), "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=900)  # a safety net: the hull cuts take CPU seconds
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "catalog.json").read_bytes() == paths.CATALOG.read_bytes()
    generated = sorted(f.relative_to(tmp_path) for f in tmp_path.rglob("*") if f.is_file())
    committed = sorted(f.relative_to(paths.OBJECTS_DIR) for sub in ("meshes", "urdf")
                       for f in (paths.OBJECTS_DIR / sub).iterdir())
    assert [g for g in generated if g.name != "catalog.json"] == committed
    for rel in committed:
        assert (tmp_path / rel).read_bytes() == (paths.OBJECTS_DIR / rel).read_bytes(), rel


def test_compound_quadrature_matches_analytic_sphere():
    element = Element("sphere", (60.0,), (0.0, 0.0, 5.0), "ball")
    props = _compound_mass_properties((element,), 0.1)
    np.testing.assert_allclose(props.com_m, [0.0, 0.0, 0.005], atol=1e-7)
    np.testing.assert_allclose(props.inertia_kg_m2, np.eye(3) * 0.4 * 0.1 * 0.03 ** 2, rtol=2e-3, atol=1e-12)
