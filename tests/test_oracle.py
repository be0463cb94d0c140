"""The oracle and `phongpack check`: GPU versus oracle, oracle versus closed form, visibility,
mutants that must fail, metrics, the command line and its bad input."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from phongpack import Light, Material, Scene, load_mesh, load_scene, oracle
from phongpack.verify.check import (DEFAULT_MAX_COVERAGE_MISMATCH, CheckGates, DEFAULT_MAX_OVER, SLACK_PIXELS, default_max_abs,
                                    run_check)
from phongpack.cli import main
from phongpack.verify.metrics import compare
from phongpack.model.scene import Camera
from phongpack.gl.shaders import DEFAULT_MAX_LIGHTS
from phongpack.gl.idpass import gpu_visibility
from phongpack.reference.visibility import Visibility, raycast_visibility

from conftest import APPEARANCE, BUNDLED, GLSL, MODELS, ROOT
from mutants import MUTANTS, make_mutant
from planar import QUAD_FACES, quad_image


@pytest.fixture
def renderer(api_renderer):
    """Every GPU test of this module runs on desktop GL and on OpenGL ES (conftest's api_renderer)."""
    return api_renderer


VARIANTS = ["gouraud", "phong", "blinn-phong"]  # the lit ones; check's default is every variant
from phongpack.model.variants import VARIANTS as ALL_VARIANTS  # noqa: E402
CHECK_SCENE = ROOT / "tests" / "data" / "check_scene.toml"


def ring_lights(count: int, seed: int) -> tuple[Light, ...]:
    rng = np.random.default_rng(seed)
    return tuple(Light(position=rng.uniform(-3, 3, 3) + [0, 0, 1.5], ambient=rng.uniform(0, 0.05, 3),
                       diffuse=rng.uniform(0, 0.6, 3), specular=rng.uniform(0, 0.6, 3),
                       attenuation=np.array([1.0, rng.uniform(0, 0.2), rng.uniform(0, 0.1)])) for _ in range(count))


@pytest.mark.parametrize("source", ["gpu", "raycast"])
@pytest.mark.parametrize("count", [1, 4, DEFAULT_MAX_LIGHTS])
@pytest.mark.parametrize("model", BUNDLED + APPEARANCE, ids=lambda p: p.stem)
def test_gpu_matches_oracle(renderer, model, count, source):
    material = Material(emission=np.array([0.02, 0.01, 0.0]), shininess=24.0)
    scene = Scene(material=material, lights=ring_lights(count, seed=count), width=48, height=40)
    loaded, frame = renderer.resolve(model, scene)
    results = run_check(renderer, loaded, frame, VARIANTS, visibility_source=source)
    for r in results:
        assert r.passed, (r.variant, r.metrics)
        assert r.metrics.pixels > 200
        if source == "gpu":
            # Same rasteriser decides coverage: identical, and float32-versus-float64 only
            # (beyond a map's decode allowance, for a textured model).
            assert r.metrics.coverage_mismatch == 0 and r.gated_max_abs < 1e-4
        else:
            assert r.metrics.coverage_mismatch <= 1e-3 * r.metrics.pixels + 2 and r.metrics.over_tol_pixels <= 1e-3 * r.metrics.pixels + 2


def test_oracle_shading_matches_closed_form_exactly():
    # Exact visibility (3D barycentrics of each ray's hit on the plane) isolates the shading half.
    fov = math.degrees(2 * math.atan(0.2))
    cam = Camera(eye=np.array([0.3, -0.2, 2.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]), fov_y=fov)
    material = Material(ambient=np.array([0.1, 0.2, 0.3]), diffuse=np.array([0.6, 0.5, 0.4]),
                        specular=np.array([0.3, 0.4, 0.5]), shininess=20.0, emission=np.array([0.05, 0.0, 0.02]))
    lights = ring_lights(5, seed=3)
    scene = Scene(camera=cam, material=material, lights=lights, width=12, height=10)
    loaded = load_mesh(MODELS / "quad.obj")
    from phongpack.model.frame import resolve_frame

    frame = resolve_frame(loaded, scene, 16)
    c = {"eye": cam.eye, "target": cam.target, "up": cam.up, "fov_y": fov}
    m = {k: getattr(material, k) for k in ("ambient", "diffuse", "specular", "shininess", "emission")}
    ls = [{k: getattr(li, k) for k in ("position", "ambient", "diffuse", "specular", "attenuation")} for li in lights]
    from planar import QUAD, rays

    d = rays(cam.eye, cam.target, cam.up, fov, 12, 10)
    t = -cam.eye[2] / d[..., 2]
    p = cam.eye + t[..., None] * d
    # Which file triangle is which planar triangle: match by vertex positions.
    order = {tuple(np.round(v, 6)): i for i, v in enumerate(loaded.positions)}
    tri = np.full((10, 12), -1)
    bary = np.zeros((10, 12, 3))
    for face in QUAD_FACES:
        a, b, cc = QUAD[list(face)]
        m2 = np.array([[b[0] - a[0], cc[0] - a[0]], [b[1] - a[1], cc[1] - a[1]]])
        sol = np.linalg.solve(m2, (p[..., :2] - a[:2]).reshape(-1, 2).T).T.reshape(10, 12, 2)
        w = np.stack([1 - sol[..., 0] - sol[..., 1], sol[..., 0], sol[..., 1]], axis=-1)
        inside = (w >= 0).all(axis=-1) & (tri < 0)
        ids = [order[tuple(np.round(QUAD[k], 6))] for k in face]
        file_tri = next(i for i, f in enumerate(loaded.faces) if sorted(f) == sorted(ids))
        perm = [list(ids).index(k) for k in loaded.faces[file_tri]]
        tri[inside] = file_tri
        bary[inside] = w[inside][:, perm]
    vis = Visibility(triangle=tri, barycentric=bary, source="exact")
    for shading, key in (("gouraud", "gouraud"), ("phong", "phong"), ("blinn-phong", "blinn-phong")):
        expected, covered = quad_image(c, m, ls, 12, 10, key)
        assert covered.all()
        got = oracle.shade_visibility(loaded, frame, vis, shading)
        np.testing.assert_allclose(got, expected, atol=1e-12)
    # The whole oracle with raycast visibility: float32 hit points, so 1e-5.
    for shading in VARIANTS:
        expected, _ = quad_image(c, m, ls, 12, 10, shading)
        np.testing.assert_allclose(oracle.render(loaded, scene, shading, visibility="raycast"), expected, atol=1e-5)


def test_oracle_numerical_policy():
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    p = np.zeros((3, 3))
    material = Material(ambient=np.full(3, 0.1), diffuse=np.full(3, 0.5), specular=np.full(3, 0.25),
                        shininess=0.0, emission=np.full(3, 0.01))
    on_surface = Light(position=np.zeros(3), ambient=np.full(3, 0.2), attenuation=np.array([2.0, 0.0, 0.0]))
    out = oracle.shade(p, n, np.array([0.0, 0.0, 3.0]), material, (on_surface,), blinn=True)
    # Row 0: l = n, n.l = 1, spec = 1 (shininess 0): 0.01 + 0.02 + (0.5 + 0.25) / 2.
    np.testing.assert_allclose(out[0], 0.405)
    # Row 1: n = 0: emission + ambient only.
    np.testing.assert_allclose(out[1], 0.03)
    # Blinn with the light exactly opposite the viewer: spec = 0, even with shininess 0.
    behind = oracle.shade(p[:1], n[:1], np.array([0.0, 0.0, -3.0]), material,
                          (Light(position=np.array([0.0, 0.0, 1.0]), ambient=np.zeros(3)),), blinn=True)
    np.testing.assert_allclose(behind[0], 0.01 + 0.5)
    assert np.isfinite(out).all()
    np.testing.assert_array_equal(oracle.policy_pow(np.array([0.0, 0.5]), 0.0), [1.0, 1.0])
    np.testing.assert_array_equal(oracle.policy_pow(np.array([0.0, 0.25]), 2.0), [0.0, 0.0625])


@pytest.mark.parametrize("model", ["sphere_high", "torus", "cube"])
def test_raycast_and_gpu_visibility_differ_only_on_edges(renderer, model):
    loaded, frame = renderer.resolve(MODELS / f"{model}.obj", Scene(width=96, height=80))
    gpu = gpu_visibility(renderer, loaded, frame)
    ray = raycast_visibility(loaded, frame)

    def near_boundary(labels: np.ndarray) -> np.ndarray:
        """Pixels with a 3x3 neighbour of another label."""
        padded = np.pad(labels, 1, mode="edge")
        out = np.zeros(labels.shape, bool)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                out |= padded[1 + dy:1 + dy + labels.shape[0], 1 + dx:1 + dx + labels.shape[1]] != labels
        return out

    coverage_diff = gpu.covered ^ ray.covered
    triangle_diff = gpu.covered & ray.covered & (gpu.triangle != ray.triangle)
    assert not (coverage_diff & ~near_boundary(gpu.covered.astype(int))).any()  # silhouettes only
    assert not (triangle_diff & ~near_boundary(gpu.triangle)).any()  # shared edges only
    assert coverage_diff.mean() < 2e-3 and triangle_diff.mean() < 5e-3
    same = gpu.covered & ray.covered & (gpu.triangle == ray.triangle)
    assert same.mean() > 0.1
    np.testing.assert_allclose(gpu.barycentric[same], ray.barycentric[same], atol=2e-3)


#: Mutants below the over-tolerance share's reach, held by the max-abs gate (tests below).
GATE_MUTANTS = ("output-brightened-0.1pct", "emission-where-nv-below-0.01")


@pytest.mark.parametrize("source", ["gpu", "raycast"])
@pytest.mark.parametrize("name", [m for m in MUTANTS if m not in GATE_MUTANTS])
def test_every_mutant_fails_the_check(tmp_path, name, source):
    from phongpack import Renderer

    glsl = make_mutant(GLSL, tmp_path / "glsl", name)
    scene = load_scene(CHECK_SCENE)
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        for model in ("sphere_high", "torus"):
            loaded, frame = r.resolve(MODELS / f"{model}.obj", scene)
            results = run_check(r, loaded, frame, VARIANTS, visibility_source=source)
            assert not all(res.passed for res in results), (name, model)
            if name == "blinn-h-not-normalised":  # Phong has no half vector: it still passes
                assert [res.passed for res in results] == [False, True, False]


def old_gates_pass(result) -> bool:
    """The over-tolerance share and coverage gates alone (what check had before max-abs)."""
    m = result.metrics
    return (m.over_tol_pixels <= DEFAULT_MAX_OVER * m.pixels + SLACK_PIXELS
            and m.coverage_mismatch <= DEFAULT_MAX_COVERAGE_MISMATCH * (m.pixels + m.coverage_mismatch) + SLACK_PIXELS)


@pytest.mark.parametrize("source", ["gpu", "raycast"])
def test_output_brightened_by_0_1_percent_fails_the_max_abs_gate(tmp_path, source):
    from phongpack import Renderer

    glsl = make_mutant(GLSL, tmp_path / "glsl", "output-brightened-0.1pct")
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        for model in ("sphere_high", "torus"):
            loaded, frame = r.resolve(MODELS / f"{model}.obj", load_scene(CHECK_SCENE))
            for res in run_check(r, loaded, frame, VARIANTS, visibility_source=source):
                assert old_gates_pass(res), (model, res.variant)  # no pixel is off by 1e-3
                assert not res.passed and res.over_max_abs_pixels > 100, (model, res.variant)
                assert res.max_abs_gate == default_max_abs(source, 12.0)


@pytest.mark.parametrize("source", ["gpu", "raycast"])
def test_emission_at_grazing_view_fails_the_max_abs_gate(tmp_path, source):
    # 8 of 23,000 sphere pixels have n.v < 0.01 at 256x256: under the 0.1% share, over the gate.
    from phongpack import Renderer

    glsl = make_mutant(GLSL, tmp_path / "glsl", "emission-where-nv-below-0.01")
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        loaded, frame = r.resolve(MODELS / "sphere_high.obj", load_scene(CHECK_SCENE).with_size(256, 256))
        results = {res.variant: res for res in run_check(r, loaded, frame, VARIANTS, visibility_source=source)}
    assert results["gouraud"].passed  # gouraud.frag is not mutated
    for variant in ("phong", "blinn-phong"):
        res = results[variant]
        assert old_gates_pass(res), variant
        assert not res.passed and res.over_max_abs_pixels > SLACK_PIXELS and res.gated_max_abs > 0.05, variant


@pytest.mark.parametrize("source", ["gpu", "raycast"])
@pytest.mark.parametrize("model", BUNDLED + APPEARANCE, ids=[p.stem for p in BUNDLED + APPEARANCE])
def test_clean_shaders_pass_the_max_abs_gate_on_every_bundled_model(renderer, model, source):
    for scene in (Scene(width=64, height=64), load_scene(CHECK_SCENE)):
        loaded, frame = renderer.resolve(model, scene)
        for res in run_check(renderer, loaded, frame, VARIANTS, visibility_source=source):
            assert res.passed, (model.name, res.variant, res.gated_max_abs, res.over_max_abs_pixels)
            assert res.max_abs_gate == default_max_abs(source, max(m.shininess for m in frame.materials))
            assert res.over_max_abs_pixels <= SLACK_PIXELS


def test_raycast_admits_the_triangle_across_a_split_edge(renderer):
    # The cube's faces share no vertices (split normals): where a ray and the rasteriser split
    # a pixel centre on an edge differently the colours differ by ~0.2. The edge neighbours
    # (rays moved by EDGE_OFFSET_PX) make the other face admissible there, and nothing else.
    from phongpack.verify.check import check_variant, edge_neighbours

    # A view where pixel centres fall on face edges: the cube on its bounding sphere (radius
    # sqrt(0.75)) from FRAME_DIRECTION at 1.05x the fitting distance. Pinned, as it is a
    # coincidence of this view, not of the automatic framing.
    from phongpack.model.camera import FRAME_DIRECTION

    distance = math.sqrt(0.75) / math.sin(math.radians(22.5)) * 1.05
    camera = Camera(eye=FRAME_DIRECTION * distance, target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]),
                    near=distance - 1.3, far=distance + 1.3)
    loaded, frame = renderer.resolve(MODELS / "cube.obj", Scene(camera=camera, width=128, height=128))
    vis = raycast_visibility(loaded, frame)
    neighbours = edge_neighbours(loaded, frame, vis)
    assert 0 < sum(int(n.covered.sum()) for n in neighbours) < 100
    for variant in VARIANTS:
        with_edges = check_variant(renderer, loaded, frame, variant, None, "raycast", vis=vis)
        without = check_variant(renderer, loaded, frame, variant, None, "raycast", vis=vis, admit=())
        assert with_edges.passed and with_edges.gated_max_abs < 1e-4, variant
        assert without.gated_max_abs > 0.1, variant


def test_max_abs_override_and_report_fields(renderer):
    loaded, frame = renderer.resolve(MODELS / "torus.obj", load_scene(CHECK_SCENE))
    tight = run_check(renderer, loaded, frame, ["phong"], visibility_source="gpu", gates=CheckGates(max_abs=1e-9))[0]
    assert not tight.passed and tight.max_abs_gate == 1e-9 and tight.over_max_abs_pixels > SLACK_PIXELS
    loose = run_check(renderer, loaded, frame, ["phong"], visibility_source="gpu", gates=CheckGates(max_abs=1.0))[0]
    assert loose.passed and loose.over_max_abs_pixels == 0
    entry = tight.as_dict()
    assert entry["max_abs_gate"] == 1e-9 and entry["gated_max_abs"] == tight.gated_max_abs > 1e-9
    assert entry["over_max_abs_pixels"] == tight.over_max_abs_pixels and entry["pass"] is False


def test_max_abs_flag(capsys):
    args = ["check", str(MODELS / "torus.obj"), "--scene", str(CHECK_SCENE), "--shading", "phong", "--visibility", "gpu"]
    code = main(args + ["--max-abs", "1e-9"])
    assert code == 1
    assert "1.00e-09" in capsys.readouterr().out
    assert main(args) == 0
    assert f"{default_max_abs('gpu', 12.0):.2e}" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(args + ["--max-abs", "-1"])
    assert exc.value.code == 2 and "--max-abs" in capsys.readouterr().err


def test_unmutated_shaders_pass_the_mutation_scene(renderer):
    scene = load_scene(CHECK_SCENE)
    for model in ("sphere_high", "torus"):
        loaded, frame = renderer.resolve(MODELS / f"{model}.obj", scene)
        assert all(r.passed for r in run_check(renderer, loaded, frame, VARIANTS, visibility_source="gpu"))


@pytest.mark.slow  # runs another program (a subprocess or a -j worker pool)
def test_mutant_fails_through_the_command_line(tmp_path):
    glsl = make_mutant(GLSL, tmp_path / "glsl", "output-scaled-1.003")
    result = subprocess.run([sys.executable, "-m", "phongpack", "check", str(MODELS / "sphere_high.obj"), "--scene",
                             str(CHECK_SCENE), "--glsl-dir", str(glsl)], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 1, result.stdout + result.stderr
    assert result.stdout.count("FAIL") == 3


def test_real_meshes_pass_every_variant(renderer, extra_models):
    for path in extra_models:
        for source in ("gpu", "raycast"):
            loaded, frame = renderer.resolve(path, Scene(width=64, height=64))
            for r in run_check(renderer, loaded, frame, VARIANTS, visibility_source=source):
                assert r.passed, (path.name, source, r.variant, r.metrics)


def test_metrics_on_known_arrays():
    a = np.zeros((2, 2, 4))
    b = np.zeros((2, 2, 4))
    a[..., 3] = b[..., 3] = 1
    a[0, 0, 3] = 0  # coverage mismatch
    a[1, 1, :3] = [0.5, 0.5, 0.5]
    b[1, 1, :3] = [0.5, 0.5, 0.502]
    m = compare(a, b, tol=1e-3)
    assert m.coverage_mismatch == 1 and m.pixels == 3
    assert m.max_abs == pytest.approx(0.002)
    assert m.mean_abs == pytest.approx(0.002 / 9)
    assert m.rmse == pytest.approx(math.sqrt(0.002**2 / 9))
    assert m.psnr == pytest.approx(10 * math.log10(9 / 0.002**2))
    assert m.over_tol_fraction == pytest.approx(1 / 3)
    assert compare(b, b, 1e-3).as_dict()["psnr"] == 999.0


def test_check_command_and_report(tmp_path, capsys):
    report = tmp_path / "report"
    code = main(["check", str(MODELS / "torus.obj"), "--size", "32x24", "--report", str(report)])
    out = capsys.readouterr().out
    assert code == 0
    assert out.count(" pass") == len(ALL_VARIANTS) and "max_abs" in out and "psnr" in out
    metrics = json.loads((report / "metrics.json").read_text())
    assert set(metrics["variants"]) == set(ALL_VARIANTS)
    for entry in metrics["variants"].values():
        wanted = {"max_abs", "mean_abs", "rmse", "psnr", "over_tol_fraction", "coverage_mismatch", "pass"}
        assert wanted <= set(entry)
        assert entry["pass"] is True
    for variant in VARIANTS:
        names = sorted(p.name for p in (report / variant).iterdir())
        assert names == ["diff.png", "gpu.npy", "oracle.npy", "side_by_side.png"]
        assert np.load(report / variant / "gpu.npy").shape == (24, 32, 4)
    # An existing report is kept unless --overwrite.
    before = (report / "metrics.json").read_bytes()
    code = main(["check", str(MODELS / "torus.obj"), "--size", "8x8", "--report", str(report)])
    assert code == 2
    assert "not empty; pass --overwrite" in capsys.readouterr().err
    assert (report / "metrics.json").read_bytes() == before


def test_check_single_variant_and_gpu_visibility(capsys):
    assert main(["check", str(MODELS / "cube.obj"), "--shading", "phong,gouraud", "--visibility", "gpu",
                 "--size", "16x16"]) == 0
    out = capsys.readouterr().out
    assert "phong" in out and "gouraud" in out and "blinn-phong" not in out


@pytest.mark.parametrize("args,message", [
    (["--tol", "-1"], "--tol: expected a positive number; got '-1'"),
    (["--tol", "0"], "--tol: expected a positive number; got '0'"),
    (["--tol", "abc"], "--tol: expected a positive number; got 'abc'"),
    (["--tol", "nan"], "--tol: expected a positive number; got 'nan'"),
    (["--max-over", "2"], "--max-over: expected a number from 0 to 1"),
    (["--shading", "toon"], "--shading: expected all or a comma-separated list"),
    (["--visibility", "xray"], "invalid choice: 'xray'"),
])
def test_check_bad_arguments(capsys, args, message):
    try:
        code = main(["check", str(MODELS / "cube.obj"), *args])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1


def test_check_rejects_what_render_rejects(tmp_path, capsys):
    bad = tmp_path / "s.toml"
    bad.write_text("[material]\nshininess = -2\n")
    code = main(["check", str(MODELS / "cube.obj"), "--scene", str(bad)])
    assert code == 2
    assert "material.shininess: expected a finite number >= 0" in capsys.readouterr().err
    code = main(["check", str(tmp_path / "nope.obj")])
    assert code == 2
    assert "model file not found" in capsys.readouterr().err


def test_check_report_folder_not_writable(tmp_path, capsys, monkeypatch):
    import os

    parent = tmp_path / "locked"
    parent.mkdir()
    real_access = os.access
    # chmod does not stop root (CI runs as root), so the permission answer is simulated.
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p) == str(parent) else real_access(p, mode))
    code = main(["check", str(MODELS / "cube.obj"), "--size", "8x8", "--report", str(parent / "r")])
    assert code == 2
    err = capsys.readouterr().err
    assert "is not writable" in err and err.count("\n") == 1
    assert list(parent.iterdir()) == []
    afile = tmp_path / "file"
    afile.write_text("x")
    code = main(["check", str(MODELS / "cube.obj"), "--report", str(afile / "r")])
    assert code == 2
    assert "parent folder" in capsys.readouterr().err


@pytest.mark.parametrize("model", ["cube.obj", "two_materials.obj", "scene.glb", "torus.obj"])
def test_edge_neighbours_cast_only_boundary_pixels_and_miss_none(renderer, model):
    # The triangles across an edge within EDGE_OFFSET_PX, against an independent reference: the
    # whole image cast again with the projection moved by that much left, right, up and down.
    # admissible() at every covered pixel and edge_neighbours() (boundary pixels only) must find
    # exactly the triangles the moved images hold where they differ.
    from dataclasses import replace as replace_frame

    from phongpack.verify.check import EDGE_OFFSET_PX, admissible, edge_neighbours

    loaded, frame = renderer.resolve(MODELS / model, Scene(width=96, height=80))
    vis = raycast_visibility(loaded, frame)
    reference = set()
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        shift = np.eye(4)
        shift[0, 3] = 2.0 * dx * EDGE_OFFSET_PX / frame.width
        shift[1, 3] = 2.0 * dy * EDGE_OFFSET_PX / frame.height
        moved = raycast_visibility(loaded, replace_frame(frame, projection=shift @ frame.projection))
        other = vis.covered & moved.covered & (moved.triangle != vis.triangle)
        reference |= set(zip(np.flatnonzero(other).tolist(), moved.triangle[other].tolist()))
    assert reference
    everywhere = np.flatnonzero(vis.covered)
    found = admissible(loaded, frame, everywhere, vis.triangle.reshape(-1)[everywhere],
                       vis.barycentric.reshape(-1, 3)[everywhere], ("edges",))
    assert set(zip(everywhere[found.at].tolist(), found.triangle.tolist())) == reference
    fast = edge_neighbours(loaded, frame, vis)
    assert {(int(p), int(n.triangle.reshape(-1)[p])) for n in fast for p in np.flatnonzero(n.covered)} >= reference
