"""The renderer against qmcgi-render (another process, the same library):
the same options give the same particle pass (the report's solution
hash) and an image equal to the .hdr to RGBE precision."""

import json
import os

import numpy as np
import pytest

import qmcgi
from conftest import run

# (scene, qmcgi-render arguments, render() keywords): the same request
# written both ways.
CASES = [
    ("furnace", ["-vp", "0.5", "0.05", "0.5", "-vd", "0", "1", "0", "-vu", "0",
                 "0", "1", "-vh", "100", "--elements", "0.5"],
     dict(camera=dict(vp=(0.5, 0.05, 0.5), vd=(0, 1, 0), vu=(0, 0, 1), vh=100),
          elements=0.5)),
    # no -vp: placed inside the bounds along -vd
    ("cbox", ["-vd", "0", "0", "1", "-vu", "0", "1", "0", "-vh", "39.31",
              "--sampler", "sobol", "--spp", "2", "--direct", "2"],
     dict(camera=qmcgi.Camera(vd=(0, 0, 1), vu=(0, 1, 0), vh=39.31),
          sampler="sobol", spp=2, direct=2)),
    # every term: specular, caustics, transmission, photon gathering; the
    # Camera's default direction given to qmcgi-render, which without view
    # flags chooses a view of its own
    ("gallery", ["-vd", "0", "1", "0", "-vu", "0", "0", "1",
                 "--indirect", "photons", "--gather", "16",
                 "--photon-nearest", "8", "--lamps", "power"],
     dict(indirect="photons", gather=16, photon_nearest=8, lamps="power")),
]


@pytest.mark.parametrize("name,cli,kw", CASES, ids=[c[0] for c in CASES])
def test_render_equals_qmcgi_render(tmp_path, render_tool, source_dir, name,
                                    cli, kw):
    scene = os.path.join(source_dir, "examples", "scenes", name + ".mgf")
    hdr, rep_path = tmp_path / "out.hdr", tmp_path / "report.json"
    # one render with qmc_gi_render's fixed randomisation (--single-pass),
    # the scene's own elements unless the case meshes it (--elements none:
    # qmcgi-render meshes finely by default)
    common = ["-x", "32", "-y", "24", "--threads", "2", "--eps", "0",
              "--paths", "20000", "--single-pass"]
    if "--elements" not in cli:
        common += ["--elements", "none"]
    run([render_tool, scene, "-o", str(hdr), "--report", str(rep_path)]
        + common + cli)
    cli_report = json.loads(rep_path.read_text())
    img, rep = qmcgi.render(scene, 32, 24, threads=2, eps=0, paths=20000,
                            **kw)
    assert img.shape == (24, 32, 3) and img.dtype == np.float32
    assert rep["solution_hash"] == cli_report["solution_hash"]
    for key in ("paths", "converged", "effects", "indirect", "elements",
                "rays", "hits", "photons", "caustic_photons", "render_rays"):
        assert rep[key] == cli_report[key], key
    # RGBE keeps each channel within 2^-8 of the pixel's largest channel
    # (image.h); the .hdr read back is that encoding of the CLI's image.
    ref = qmcgi.read_hdr(hdr)
    bound = np.max(img, axis=2, keepdims=True) * 2.0**-8
    assert np.all(np.abs(ref - img) <= bound * (1 + 1e-6))
    assert np.mean(img) > 0


def test_scene_object_and_info(source_dir):
    path = os.path.join(source_dir, "examples", "scenes", "furnace.mgf")
    with qmcgi.load_scene(path) as s:
        info = s.info
        assert info["emitter_count"] == 6 and info["closed"] == 1
        assert info["bounds_min"] == [0, 0, 0] and info["bounds_max"] == [1, 1, 1]
        a, ra = qmcgi.render(s, 8, 8, paths=20000, eps=0, threads=1)
        b, rb = qmcgi.render(s, 8, 8, paths=20000, eps=0, threads=2)
    # the image does not depend on the number of threads (gi.h)
    assert np.array_equal(a, b) and ra["solution_hash"] == rb["solution_hash"]
    with pytest.raises(ValueError):
        s.info  # closed


def test_errors(tmp_path, source_dir):
    bad = tmp_path / "bad.mgf"
    bad.write_text("m mat =\n  rd 0.5\nv a =\n  p 0 0 zero\n")
    with pytest.raises(qmcgi.QmcError) as e:
        qmcgi.load_scene(bad)
    err = e.value
    assert err.status_name == "QMC_ERR_PARSE"
    assert err.file.endswith("bad.mgf") and err.line == 4 and err.column > 0
    assert str(err).startswith(f"{err.file}:4:{err.column}: ")
    with pytest.raises(qmcgi.QmcError) as e:
        qmcgi.load_scene(tmp_path / "none.mgf")
    assert e.value.status_name == "QMC_ERR_IO"
    dark = tmp_path / "dark.mgf"
    dark.write_text("m w =\n  rd .5\nv a =\n  p 0 0 0\nv b =\n  p 1 0 0\n"
                    "v c =\n  p 0 1 0\nf a b c\n")
    with pytest.raises(qmcgi.QmcError) as e:
        qmcgi.render(dark, 4, 4)
    assert e.value.status_name == "QMC_ERR_UNSUPPORTED"
    with pytest.raises(qmcgi.QmcError):
        qmcgi.read_hdr(bad)
    furnace = os.path.join(source_dir, "examples", "scenes", "furnace.mgf")
    with pytest.raises(TypeError):
        qmcgi.render(furnace, 4, 4, no_such_option=1)
    with pytest.raises(ValueError):
        qmcgi.render(furnace, 0, 4)
    with pytest.raises(ValueError):
        qmcgi.render(furnace, 4, 4, sampler="hammersley")
    with pytest.raises(ValueError):
        qmcgi.render(furnace, 4, 4, spp=0)
    with pytest.raises(TypeError):
        qmcgi.render(furnace, 4, 4, paths="many")
    with pytest.raises(ValueError):
        qmcgi.render(furnace, 4, 4, elements=0.5, element_count=10)
    with pytest.raises(TypeError):
        qmcgi.render(furnace, 4, 4, camera=[0, 0, 0])
    with pytest.raises(ValueError):
        qmcgi.render(furnace, 4, 4, camera=dict(vd=(0, 0, 0)), paths=1000)
    # a camera the library refuses: vu parallel to vd
    with pytest.raises(qmcgi.QmcValueError):
        qmcgi.render(furnace, 4, 4, camera=dict(vd=(0, 0, 1), vu=(0, 0, 1)),
                     paths=1000)


def test_progressive_equals_qmcgi_render(tmp_path, render_tool, source_dir):
    """By passes (qmcgi-render's default): the same passes give the same
    image as qmcgi-render's, and the report its estimate and its stop."""
    scene = os.path.join(source_dir, "examples", "scenes", "cbox.mgf")
    hdr, rep_path = tmp_path / "out.hdr", tmp_path / "report.json"
    view = ["-vp", "0.278", "0.273", "-0.8", "-vd", "0", "0", "1", "-vu", "0",
            "1", "0", "-vh", "39.3"]
    run([render_tool, scene, "-o", str(hdr), "--report", str(rep_path),
         "-x", "24", "-y", "16", "--threads", "2", "--paths", "20000",
         "--elements", "none", "--passes", "3", "--target-error", "0"]
        + view)
    cli = json.loads(rep_path.read_text())
    img, rep = qmcgi.render(
        scene, 24, 16, camera=dict(vp=(0.278, 0.273, -0.8), vd=(0, 0, 1),
                                   vu=(0, 1, 0), vh=39.3),
        progressive=True, threads=2, paths=20000, passes=3, target_error=0)
    assert rep["passes"] == cli["passes"] == 3 and rep["stop"] == "passes"
    assert abs(rep["estimated_rmse"] - cli["estimated_rmse"]) < 1e-12
    assert rep["error"].shape == img.shape and np.all(rep["error"] >= 0)
    ref = qmcgi.read_hdr(hdr)
    bound = np.max(img, axis=2, keepdims=True) * 2.0**-8
    assert np.all(np.abs(ref - img) <= bound * (1 + 1e-6))
    # the path tracer to a target: it stops there
    img, rep = qmcgi.render(scene, 16, 16, progressive=True, method="path",
                            target_error=0.3, threads=2)
    assert rep["stop"] == "target" and rep["estimated_rmse"] <= 0.3
    with pytest.raises(ValueError):
        qmcgi.render(scene, 8, 8, method="nope")
