"""Ingest: every supported format lands in millimetres, defects are repaired and reported, bad files are refused
with one clear message."""
from pathlib import Path

import numpy as np
import pytest
import trimesh

from ocmg.ingest import IngestConfig, IngestError, find_part_files, infer_units, ingest, safe_name

REALPARTS = Path(__file__).resolve().parents[2] / "shared" / "realparts"


def box(extents=(800.0, 500.0, 300.0)):
    return trimesh.creation.box(extents)


@pytest.mark.parametrize("name,kind", [
    ("part.stl", "stl"), ("PART.STL", "stl"), ("ascii.stl", "stl_ascii"), ("part.obj", "obj"),
    ("part.ply", "ply"), ("part.off", "off"), ("part.glb", "glb"),
])
def test_mesh_formats_read_in_mm(tmp_path, name, kind):
    mesh = box((0.8, 0.5, 0.3)) if kind == "glb" else box()
    data = mesh.export(file_type=kind)
    (tmp_path / name).write_bytes(data if isinstance(data, bytes) else data.encode())
    part = ingest(tmp_path / name)
    assert part.mesh is not None and len(part.mesh.faces) == 12
    assert np.allclose(sorted(part.extents_mm), [300, 500, 800], atol=1e-3)
    assert part.units == ("m" if kind == "glb" else "mm")
    if kind == "glb":
        assert "declared" in part.units_reason


def test_point_clouds(tmp_path):
    pts = trimesh.sample.sample_surface(box(), 2000, seed=1)[0]
    np.savetxt(tmp_path / "scan.xyz", pts)
    trimesh.PointCloud(pts).export(tmp_path / "scan.ply")
    for f in ("scan.xyz", "scan.ply"):
        part = ingest(tmp_path / f)
        assert part.mesh is None and part.points_mm.shape == (2000, 3)
        assert np.allclose(sorted(part.extents_mm), [300, 500, 800], atol=1.0)
    import open3d as o3d
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    o3d.io.write_point_cloud(str(tmp_path / "scan.pcd"), cloud)
    assert ingest(tmp_path / "scan.pcd").points_mm.shape == (2000, 3)


def test_units_inferred_declared_and_forced(tmp_path):
    mesh = box((0.8, 0.5, 0.3))  # metres
    mesh.export(tmp_path / "m.stl")
    part = ingest(tmp_path / "m.stl")
    assert part.units == "m" and "bounding box" in part.units_reason
    assert np.isclose(part.extents_mm.max(), 800)
    inch = box((20.0, 10.0, 5.0))  # 508 mm long: read as inch, not a 20 mm trinket
    inch.export(tmp_path / "inch.stl")
    assert ingest(tmp_path / "inch.stl").units == "inch"
    forced = ingest(tmp_path / "inch.stl", IngestConfig(units="cm"))
    assert forced.units == "cm" and np.isclose(forced.extents_mm.max(), 200)
    text = "# exported by CAD, units: cm\n" + box((80.0, 50.0, 30.0)).export(file_type="obj")
    (tmp_path / "decl.obj").write_text(text)
    declared = ingest(tmp_path / "decl.obj")
    assert declared.units == "cm" and declared.units_reason == "declared by the file"
    assert any(line.startswith("units: cm") for line in declared.log)


def test_infer_units_prefers_mm_when_plausible():
    assert infer_units(450.0)[0] == "mm"
    assert infer_units(1.2)[0] == "m"
    assert infer_units(0.02)[0] == "m"  # nothing fits: the closest reading wins


def test_repairs_are_reported(tmp_path):
    a, b = box(), box()
    b.apply_translation([2000, 0, 0])
    b.invert()  # inside-out second body
    soup = trimesh.util.concatenate([a, b])
    faces = np.vstack([soup.faces, soup.faces[:1], [[0, 0, 1]]])  # a duplicate and a degenerate face
    raw = trimesh.Trimesh(soup.vertices[soup.faces].reshape(-1, 3), np.arange(len(soup.faces) * 3).reshape(-1, 3),
                          process=False)  # unshared vertices, as in STL
    raw = trimesh.Trimesh(np.vstack([raw.vertices, soup.vertices]),
                          np.vstack([raw.faces, faces[-2:] + len(raw.vertices)]), process=False)
    raw.export(tmp_path / "messy.stl")
    part = ingest(tmp_path / "messy.stl")
    text = "\n".join(part.log)
    assert "merged" in text and "degenerate or duplicate" in text and "2 separate bodies" in text
    assert "re-oriented" in text
    assert part.mesh.is_watertight and part.mesh.volume > 0
    assert len(part.mesh.faces) == 24


@pytest.mark.parametrize("content,problem", [
    (b"", "empty"),
    (b"this is not a mesh at all\x00\x01", "no readable geometry"),
    (b"solid x\nendsolid x\n", "no"),
    (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
    (b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "NaN"),
    (b"v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n", "zero extent"),
])
def test_bad_files_rejected_with_one_clear_message(tmp_path, content, problem):
    suffix = ".stl" if content.startswith((b"solid", b"this")) or content == b"" else ".obj"
    path = tmp_path / f"bad{suffix}"
    path.write_bytes(content)
    with pytest.raises(IngestError) as err:
        ingest(path)
    assert str(path) in str(err.value) and problem in str(err.value)


def test_limits_and_unknown_types(tmp_path):
    box().export(tmp_path / "big.stl")
    with pytest.raises(IngestError, match="over the limit"):
        ingest(tmp_path / "big.stl", IngestConfig(max_faces=10))
    (tmp_path / "part.step").write_text("ISO-10303-21;")
    with pytest.raises(IngestError, match="unsupported file type"):
        ingest(tmp_path / "part.step")
    with pytest.raises(IngestError, match="unknown unit"):
        ingest(tmp_path / "big.stl", IngestConfig(units="furlong"))


def test_names_are_safe_and_files_found(tmp_path):
    assert safe_name("../../etc/passwd") == "etc_passwd"
    assert safe_name("2024 bracket (rev B)") == "part_2024_bracket_rev_B"
    assert safe_name("ok_name-1") == "ok_name_1"
    (tmp_path / "sub").mkdir()
    box().export(tmp_path / "sub" / "a.STL")
    (tmp_path / "notes.txt").write_text("x")
    assert [p.name for p in find_part_files([tmp_path])] == ["a.STL"]


@pytest.mark.skipif(not REALPARTS.is_dir(), reason="shared real parts not present")
def test_every_real_part_is_read_or_refused_clearly():
    files = find_part_files([REALPARTS])
    assert len(files) >= 20
    for f in files:
        try:
            part = ingest(f)
        except IngestError as err:
            assert str(f) in str(err)
            continue
        assert part.mesh is not None and len(part.mesh.faces) > 0
        assert np.isfinite(part.mesh.vertices).all()
        assert any(line.startswith("units:") for line in part.log)


PCD_HEADER = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\n"
              "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {kind}\n")


def scan_points(n=2000):
    return trimesh.sample.sample_surface(box(), n, seed=1)[0]


def test_a_scan_whose_data_disagrees_with_its_header_is_refused(tmp_path):
    """The issue's case: a PCD promising 3 points with a short data line was planned into 31 paths."""
    short = tmp_path / "short.pcd"
    short.write_text(PCD_HEADER.format(n=3, kind="ascii") + "0 0 0\n1000 0\n0 500 0\n")
    with pytest.raises(IngestError, match="line 2 has 2 values, the header promises 3") as err:
        ingest(short)
    assert str(short) in str(err.value)
    pts = scan_points()
    missing = tmp_path / "missing.pcd"
    missing.write_text(PCD_HEADER.format(n=2001, kind="ascii") + "".join(f"{x} {y} {z}\n" for x, y, z in pts))
    with pytest.raises(IngestError, match="promises 2001 points, the file holds 2000 data lines"):
        ingest(missing)
    binary = tmp_path / "binary.pcd"
    binary.write_bytes(PCD_HEADER.format(n=2000, kind="binary").encode() + pts.astype("<f4").tobytes()[:-4])
    with pytest.raises(IngestError, match="promises 2000 points of 12 bytes, the file holds 23996 bytes"):
        ingest(binary)
    ply = trimesh.PointCloud(pts).export(file_type="ply").replace(b"element vertex 2000", b"element vertex 999999999")
    (tmp_path / "huge.ply").write_bytes(ply)
    with pytest.raises(IngestError, match="promises 999999999 vertex"):
        ingest(tmp_path / "huge.ply")
    text = box().export(file_type="ply", encoding="ascii").replace(b"element face 12", b"element face 13")
    (tmp_path / "ascii.ply").write_bytes(text)
    with pytest.raises(IngestError, match="promises 21 data lines .* holds 20"):
        ingest(tmp_path / "ascii.ply")


def test_pcd_binary_and_missing_points(tmp_path):
    pts = scan_points()
    pts[:5] = np.nan  # organised scans mark missing measurements with NaN
    f = tmp_path / "organised.pcd"
    f.write_bytes(PCD_HEADER.format(n=2000, kind="binary").encode() + pts.astype("<f4").tobytes())
    part = ingest(f)
    assert part.points_mm.shape == (1995, 3) and "dropped 5 points marked missing" in "\n".join(part.log)


def test_too_few_points_a_line_or_a_speck_is_refused(tmp_path):
    pts = scan_points()
    np.savetxt(tmp_path / "three.xyz", pts[:3])
    with pytest.raises(IngestError, match="a scan of 3 points, fewer than the 500"):
        ingest(tmp_path / "three.xyz")
    line = np.outer(np.linspace(0, 800, 1000), [1.0, 0.5, 0.2])
    np.savetxt(tmp_path / "line.xyz", line)
    with pytest.raises(IngestError, match="lie on a line"):
        ingest(tmp_path / "line.xyz")
    box((2.0, 1.0, 1.0)).export(tmp_path / "speck.stl")
    with pytest.raises(IngestError, match="2 mm across in mm, smaller than 10 mm"):
        ingest(tmp_path / "speck.stl", IngestConfig(units="mm"))
