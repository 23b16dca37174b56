"""depthfill.Completer and the input conventions of complete(): intrinsics forms, RGBDImage, depth_scale,
batches and tensors, threads, devices."""
import inspect
import subprocess
import sys

import numpy as np
import pytest

import depthfill
from depthfill import Completer, InputError, Intrinsics
from depthfill.core import complete_frame
from depthfill.pipeline import complete
from tests.conftest import REPO, shared_data
from tests.pipeline.test_complete import ExactNetwork


def _k(K):
    K = depthfill.as_intrinsics(K)
    return K.fx, K.fy, K.cx, K.cy


def test_every_intrinsics_form_gives_the_same_depth(room):
    torch = pytest.importorskip("torch")
    color, raw, K, net = room
    fx, fy, cx, cy = _k(K)
    ref = complete(color, raw, (fx, fy, cx, cy), predictor=net).depth
    Kmat = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
    forms = [Intrinsics(fx, fy, cx, cy), Intrinsics(fx, fy, cx, cy, 64, 48), Kmat, torch.from_numpy(Kmat),
             torch.from_numpy(Kmat).float(), [fx, fy, cx, cy], {"fx": fx, "fy": fy, "cx": cx, "cy": cy}]
    for form in forms:
        np.testing.assert_allclose(complete(color, raw, form, predictor=net).depth, ref, atol=1e-6,
                                   err_msg=f"intrinsics as {type(form).__name__}")


def test_a_camera_presets_name_is_its_intrinsics_fitted_to_the_frame(room):
    from depthfill.geometry import fit_intrinsics
    from depthfill.io import CAMERA_PRESETS

    color, raw, _, net = room  # 64x48: the 640x480 presets are rescaled to it
    for name in ("kinect-v1", "tum"):
        ref = complete(color, raw, fit_intrinsics(CAMERA_PRESETS[name], 64, 48), predictor=net).depth
        np.testing.assert_array_equal(complete(color, raw, name, predictor=net).depth, ref)
        np.testing.assert_array_equal(Completer(name, predictor=net)(color, raw).depth, ref)
    with pytest.raises(InputError, match="not a camera preset.*kinect-v1"):
        complete(color, raw, "kinect", predictor=net)


def test_open3d_intrinsics_and_rgbd_image(room):
    o3d = pytest.importorskip("open3d", reason="open3d (the render extra) is not installed")
    color, raw, K, net = room
    fx, fy, cx, cy = _k(K)
    ref = complete(color, raw, (fx, fy, cx, cy), predictor=net).depth
    pin = o3d.camera.PinholeCameraIntrinsic(64, 48, fx, fy, cx, cy)
    np.testing.assert_allclose(complete(color, raw, pin, predictor=net).depth, ref, atol=1e-6)
    mm = np.rint(raw * 1000).astype(np.uint16)
    ref_mm = complete(color, mm.astype(np.float32) / 1000, pin, predictor=net).depth
    rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
        o3d.geometry.Image(np.ascontiguousarray(color)), o3d.geometry.Image(mm), depth_scale=1000.0,
        depth_trunc=100.0, convert_rgb_to_intensity=False)
    for result in (complete(rgbd, pin, predictor=net), complete(rgbd, intrinsics=(fx, fy, cx, cy), predictor=net),
                   Completer(pin, predictor=net)(rgbd)):
        np.testing.assert_allclose(result.depth, ref_mm, atol=1e-4)  # 0.1 mm
    gray = o3d.geometry.RGBDImage.create_from_color_and_depth(o3d.geometry.Image(np.ascontiguousarray(color)),
                                                              o3d.geometry.Image(mm))
    with pytest.raises(InputError, match="convert_rgb_to_intensity=False"):
        complete(gray, pin, predictor=net)


def test_uint16_with_depth_scale_equals_float_metres(room):
    color, raw, K, net = room
    for scale in (1000.0, 5000.0):
        units = np.rint(raw * scale).astype(np.uint16)
        metres = units.astype(np.float32) / np.float32(scale)
        a = complete(color, units, K, predictor=net, depth_scale=scale).depth
        b = complete(color, metres, K, predictor=net).depth
        np.testing.assert_array_equal(a, b)
    with pytest.raises(InputError, match="depth_scale"):
        complete(color, np.rint(raw * 1000).astype(np.uint16), K, predictor=net)
    with pytest.raises(InputError, match="depth_scale"):
        complete(color, raw, K, predictor=net, depth_scale=1000.0)  # float metres with a scale


def test_depth_trunc_is_max_range(room):
    color, raw, K, net = room
    a = complete(color, raw, K, predictor=net, depth_trunc=3.0)
    b = complete(color, raw, K, predictor=net, max_range=3.0)
    np.testing.assert_array_equal(a.depth, b.depth)
    with pytest.raises(InputError, match="depth_trunc"):
        complete(color, raw, K, predictor=net, depth_trunc=3.0, max_range=4.0)


def test_batch_equals_frames_numpy_and_torch(room):
    torch = pytest.importorskip("torch")
    color, raw, K, net = room
    rng = np.random.default_rng(0)
    raws = np.stack([np.where(rng.random(raw.shape) < p, 0, raw) for p in (0.0, 0.2, 0.4)]).astype(np.float32)
    colors = np.stack([color] * 3)
    singles = [complete(colors[i], raws[i], K, predictor=net).depth for i in range(3)]
    batch = complete(colors, raws, K, predictor=net)
    assert len(batch) == 3 and batch.depth.shape == (3, 48, 64)
    for i in range(3):
        np.testing.assert_array_equal(batch[i].depth, singles[i])
        np.testing.assert_array_equal(batch.depth[i], singles[i])
    tc = torch.from_numpy(colors).permute(0, 3, 1, 2).float() / 255.0
    tb = Completer(K, predictor=net).complete_batch(tc, torch.from_numpy(raws)[:, None])
    assert isinstance(tb.depth, torch.Tensor) and tuple(tb.depth.shape) == (3, 1, 48, 64)
    np.testing.assert_array_equal(tb.depth[:, 0].numpy(), np.stack(singles))


def test_batched_network_equals_per_frame_network():
    """The real bundled network: one batched call gives the per-frame answers."""
    pytest.importorskip("torch")
    from depthfill.io import camera_preset, read_color, read_depth
    from depthfill.samples import SAMPLES

    color = read_color(SAMPLES / "7scenes" / "color.jpg")
    depth = read_depth(SAMPLES / "7scenes" / "depth.png", scale=1000.0, invalid_value=65535)
    K = camera_preset("kinect-v1")
    colors = np.stack([color, color[:, ::-1].copy()])
    depths = np.stack([depth, depth[:, ::-1].copy()])
    c = Completer(K, device="cpu")
    batch = c.complete_batch(colors, depths)
    for i in range(2):
        one = c(colors[i], depths[i])
        np.testing.assert_allclose(batch[i].depth, one.depth, atol=1e-4)  # 0.1 mm
        np.testing.assert_allclose(batch[i].normals, one.normals, atol=1e-2)


def test_completer_over_a_sequence_equals_complete_per_frame():
    pytest.importorskip("torch")
    from depthfill.io import camera_preset, read_color, read_depth

    data = shared_data("7scenes-redkitchen")
    K = camera_preset("kinect-v1")
    completer = Completer(K, (640, 480))
    for i in (0, 10, 20, 30):
        color = read_color(data / f"frame-{i:06d}.color.jpg")
        depth = read_depth(data / f"frame-{i:06d}.depth.png", scale=1000.0, invalid_value=65535)
        a = completer(color, depth)
        b = complete(color, depth, K)
        np.testing.assert_allclose(a.depth, b.depth, atol=1e-4)  # 0.1 mm
    assert completer.device == "cpu"


@pytest.mark.parametrize("runtime", ["torch", "onnx"])
def test_stream_equals_frame_by_frame_in_one_or_two_processes(runtime):
    """The real bundled network (on torch and on ONNX Runtime): a stream over two worker processes gives exactly
    the per-frame answers, in order, and reads its frames lazily (at most 2 x workers ahead)."""
    pytest.importorskip("torch")
    if runtime == "onnx":
        pytest.importorskip("onnxruntime")
    from depthfill.io import camera_preset, read_color, read_depth
    from depthfill.samples import SAMPLES

    from depthfill.geometry import resize_with_intrinsics

    K0 = camera_preset("kinect-v1")
    color, K = resize_with_intrinsics(read_color(SAMPLES / "7scenes" / "color.jpg"), K0, (320, 240),
                                      interpolation="area")
    depth, _ = resize_with_intrinsics(read_depth(SAMPLES / "7scenes" / "depth.png", scale=1000.0, invalid_value=65535),
                                      K0, (320, 240), interpolation="nearest")
    frames = [(color, depth), (color[:, ::-1].copy(), depth[:, ::-1].copy()), (color[::-1].copy(), depth[::-1].copy()),
              (color[::-1, ::-1].copy(), depth[::-1, ::-1].copy()), (color, depth), (color[:, ::-1].copy(), depth)]
    # one thread everywhere: in fp32 (CPUs without bf16) oneDNN's convolutions round differently with another
    # thread count (~1 ulp of the normals, 2e-7 m of depth), and the measured default may pick 1 or 2 per call
    c = Completer(K, device="cpu", max_range=6.0, threads=1, runtime=runtime)
    singles = [c(col, dep).depth for col, dep in frames]
    assert c.predictor.describe()["engine"] == {"torch": "torch", "onnx": "onnxruntime"}[runtime]
    read = []

    def lazy():
        for i, f in enumerate(frames):
            read.append(i)
            yield f

    stream = c.stream(lazy(), workers=2)
    first = next(stream)
    assert len(read) == 4  # 2 x workers frames in flight, not the whole sequence
    assert first.network == c(*frames[0]).network      # the workers' record names the same network
    streamed = [first.depth] + [r.depth for r in stream]
    sequential = [r.depth for r in c.stream(frames)]
    assert len(streamed) == len(sequential) == len(frames)
    for a, b, s in zip(singles, streamed, sequential):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, s)
    with pytest.raises(InputError, match="single frames"):
        list(c.stream([(np.stack([color] * 2), np.stack([depth] * 2))], workers=2))
    with pytest.raises(InputError, match="workers"):
        next(c.stream(frames, workers=0))


def test_completer_options_pass_through_and_sizes(room):
    color, raw, K, net = room
    c = Completer(K, predictor=net, preserve_observed=True, bound_margin=None)
    out = c(color, raw)
    np.testing.assert_array_equal(out.depth[raw > 0], raw[raw > 0])
    assert c.size == (64, 48)
    with pytest.raises(InputError, match="64x48"):
        c(color[:32], raw[:32])
    with pytest.raises(TypeError, match="unknown option"):
        Completer(K, predictor=net, max_rnage=3.0)


def test_complete_signature_shows_real_keywords():
    sig = inspect.signature(complete)
    kinds = {p.kind for p in sig.parameters.values()}
    assert inspect.Parameter.VAR_KEYWORD not in kinds
    for name in ("threads", "device", "depth_scale", "depth_trunc", "model", "max_range"):
        assert name in sig.parameters
    # every per-frame option of the pipeline is a keyword of complete() (and so of Completer)
    for name, p in inspect.signature(complete_frame).parameters.items():
        if p.kind is inspect.Parameter.KEYWORD_ONLY:
            assert name in sig.parameters, f"complete() lacks the pipeline option {name!r}"
    assert "threads" in (complete.__doc__ or "")


def test_threads_are_restored(room):
    torch = pytest.importorskip("torch")
    color, raw, K, net = room
    before = torch.get_num_threads()
    seen = []

    class Spy(ExactNetwork):
        def predict(self, color, depth=None):
            seen.append(torch.get_num_threads())
            return super().predict(color, depth)

    spy = Spy(net.normals, net.p)
    complete(color, raw, K, predictor=spy, threads=1)
    complete(color, raw, K, predictor=spy, threads=2)
    assert seen == [1, 2]
    assert torch.get_num_threads() == before
    with pytest.raises(InputError, match="threads"):
        complete(color, raw, K, predictor=spy, threads=-1)


def test_cuda_without_gpu_fails_clearly(room, tmp_path):
    torch = pytest.importorskip("torch")
    if torch.cuda.is_available():
        pytest.skip("a CUDA GPU is present")
    color, raw, K, _ = room
    with pytest.raises(InputError, match="cuda"):
        Completer(K, device="cuda")
    with pytest.raises(InputError, match="cuda"):
        complete(color, raw, K, device="cuda")
    from depthfill.cli import main
    from depthfill.samples import SAMPLES

    rc = main(["complete", "--color", str(SAMPLES / "7scenes" / "color.jpg"), "--depth",
               str(SAMPLES / "7scenes" / "depth.png"), "--camera", "kinect-v1", "-o", str(tmp_path / "o.png"),
               "--device", "cuda"])
    assert rc == 2 and not (tmp_path / "o.png").exists()


def test_python_m_depthfill_help():
    out = subprocess.run([sys.executable, "-m", "depthfill", "--help"], capture_output=True, text=True, cwd=REPO,
                         timeout=120)
    assert out.returncode == 0 and "complete" in out.stdout
    out = subprocess.run([sys.executable, "-m", "depthfill", "complete", "--help"], capture_output=True, text=True,
                         cwd=REPO, timeout=120)
    assert out.returncode == 0 and "examples:" in out.stdout and "--threads" in out.stdout


def test_every_help_has_examples():
    import argparse

    from depthfill.cli import COMMANDS, build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert "examples:" in parser.format_help()
    assert set(sub.choices) == {name.replace("_", "-") for name in COMMANDS}
    import re

    def joined(text):  # an example's "\<newline>" in a non-raw string runs two lines together
        return re.search(r"^ *depthfill .*\S {5,}-+\w", text, re.M)

    for name, command in sub.choices.items():
        text = command.format_help()
        assert "examples:" in text, f"depthfill {name} --help shows no examples section"
        assert not joined(text), f"depthfill {name} --help: {joined(text).group(0)!r}"
        for action in command._actions:  # make-dataset fuse / synth / ...
            if isinstance(action, argparse._SubParsersAction):
                for inner_name, inner in action.choices.items():
                    assert "examples:" in inner.format_help(), f"depthfill {name} {inner_name} --help"
                    assert not joined(inner.format_help()), f"depthfill {name} {inner_name} --help"


def test_intrinsics_of_another_resolution_follow_one_rule_in_the_api_and_the_cli(frame, capsys):
    """A preset's 640x480 intrinsics on a 64x48 frame: complete(), Completer and `depthfill complete --camera`
    all rescale them (geometry.fit_intrinsics) and give the same depth; on a frame of another aspect ratio all
    refuse with the same message."""
    from depthfill.cli import main
    from depthfill.frame_io import read_frame
    from depthfill.geometry import fit_intrinsics
    from depthfill.io import CAMERA_PRESETS, read_depth, write_color, write_depth

    d, _ = frame
    tum = CAMERA_PRESETS["tum"]
    color, raw = read_frame(d / "c.png", d / "d.png", depth_scale=1000)
    api = complete(color, raw, tum, method="smooth")
    assert api.intrinsics == fit_intrinsics(tum, 64, 48) and api.intrinsics.fx == pytest.approx(52.5)
    assert main(["complete", "--color", str(d / "c.png"), "--depth", str(d / "d.png"), "--camera", "tum",
                 "-o", str(d / "o.npy"), "--method", "smooth"]) == 0
    np.testing.assert_array_equal(read_depth(d / "o.npy"), api.depth)
    assert Completer(tum, (64, 48), method="smooth").intrinsics == api.intrinsics
    c = Completer(tum, method="smooth")
    np.testing.assert_array_equal(c(color, raw).depth, api.depth)
    assert c.size == (64, 48) and c.intrinsics == api.intrinsics

    with pytest.raises(InputError, match="intrinsics are for 640x480 images but .* 64x40 \\(another aspect ratio"):
        complete(color[:40], raw[:40], tum, method="smooth")
    with pytest.raises(InputError, match="another aspect ratio"):
        Completer(tum, (64, 40))
    write_color(d / "c40.png", color[:40])
    write_depth(d / "d40.png", raw[:40], scale=1000)
    capsys.readouterr()
    assert main(["complete", "--color", str(d / "c40.png"), "--depth", str(d / "d40.png"), "--camera", "tum",
                 "-o", str(d / "o40.png"), "--method", "smooth"]) == 2
    assert "intrinsics are for 640x480 images but the depth image is 64x40 (another aspect ratio" in \
        capsys.readouterr().err
    assert not (d / "o40.png").exists()
