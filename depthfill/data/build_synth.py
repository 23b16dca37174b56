"""Build a synthetic dataset: procedural rooms, shaded color, exact depth / normals / boundaries, and raw depth
from the sensor model. Deterministic for a seed (each scene has its own seed derived from the master seed and
the scene index, so the output does not depend on the number of workers)."""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..types import Intrinsics
from .format import make_mask, write_manifest, write_sample

#: zlib level of the PNGs the synthetic builder writes (OpenCV; 1 is ~5x faster than Pillow's 6, files ~10% bigger).
PNG_COMPRESSION = 1
#: Embree threads per ray-casting call: the builder runs one process per core, so 1.
RAYCAST_THREADS = 1

#: Horizontal field of view of the synthetic camera follows the Kinect v1 (fx = 585 at 640 px wide).
KINECT_FX_PER_WIDTH = 585.0 / 640.0


def synth_intrinsics(width: int, height: int) -> Intrinsics:
    """Intrinsics of the synthetic camera at width x height: fx = fy = 585/640 * width, centred."""
    f = KINECT_FX_PER_WIDTH * width
    return Intrinsics(f, f, (width - 1) / 2.0, (height - 1) / 2.0, width, height)


def scene_seed(seed: int, scene_index: int) -> np.random.SeedSequence:
    """The seed sequence of scene ``scene_index`` under master ``seed``."""
    return np.random.SeedSequence([int(seed), int(scene_index)])


@dataclasses.dataclass(frozen=True)
class SynthView:
    """One synthetic view in memory (units as in depthfill.data.format.write_sample)."""

    color: np.ndarray
    raw: np.ndarray
    depth: np.ndarray
    normals: np.ndarray
    boundary: np.ndarray
    object_ids: np.ndarray
    pose: np.ndarray


def render_scene_views(seed: int, scene_index: int, *, views: int, size: tuple[int, int] = (320, 256),
                       sensor: str = "kinect-v1", photos: np.ndarray | None = None, photo_fraction: float = 0.6):
    """Generate scene ``scene_index`` and render ``views`` views of it.

    ``photos``: (P, S, S, 3) photo patches (depthfill.render.photo.load_patches); each object (lamps and glass
    excepted) wears one with probability ``photo_fraction``, drawn from a stream of its own (the geometry, the
    poses and the sensor noise are those of the same scene without photos).

    Returns:
        (scene, list of SynthView).
    """
    from ..render.boundaries import boundary_labels
    from ..render.raycast import MeshRaycaster
    from ..render.scene import generate_room, sample_camera_poses
    from ..render.shade import material_table, shade_view
    from .sensor import simulate_raw_depth

    ss = scene_seed(seed, scene_index)
    s_scene, s_cam, s_view = ss.spawn(3)
    scene = generate_room(np.random.default_rng(s_scene), seed=int(ss.generate_state(1)[0]))
    caster = MeshRaycaster(scene.vertices, scene.triangles, object_ids=scene.object_ids,
                           corner_normals=scene.corner_normals, nthreads=RAYCAST_THREADS)
    K = synth_intrinsics(*size)
    poses = sample_camera_poses(scene, np.random.default_rng(s_cam), views, caster=caster, intrinsics=K)
    mats = material_table(scene)
    if photos is not None:
        from ..render.photo import assign_photos

        mats["photo"], mats["photo_scale"] = assign_photos(
            len(scene.materials), len(photos), fraction=photo_fraction,
            rng=np.random.default_rng([int(seed), int(scene_index), 0x70686F]),
            exclude=mats["emissive"] | mats["transparent"])
    out = []
    for T, sv in zip(poses, s_view.spawn(views)):
        rng = np.random.default_rng(sv)
        v = caster.render(K, T)
        color = shade_view(scene, caster, v, T, rng=rng, mats=mats, photos=photos)
        obj = np.maximum(v.object_ids, 0)
        raw = simulate_raw_depth(v.depth, K, sensor=sensor, rng=rng, normals=v.normals,
                                 ir_albedo=mats["ir_albedo"][obj], specular=mats["specular"][obj],
                                 transparent=mats["transparent"][obj] & (v.object_ids >= 0),
                                 object_ids=v.object_ids)
        labels = boundary_labels(v.depth, v.normals, K)
        out.append(SynthView(color=color, raw=raw, depth=v.depth, normals=v.normals, boundary=labels,
                             object_ids=v.object_ids, pose=T))
    return scene, out


def _scene_done(out_dir, scene_index: int, views: int) -> bool:
    from .format import sample_paths

    return all(p.is_file() for k in range(views)
               for p in sample_paths(out_dir, f"s{scene_index:05d}_v{k:03d}", color_ext="png").values())


def _records_from_disk(out_dir, seed, scene_index, views, size, split):
    """Manifest records of a scene already on disk (resume): poses are re-derived (cheap), fractions re-read."""
    from ..io import read_depth
    from ..render.raycast import MeshRaycaster
    from ..render.scene import generate_room, sample_camera_poses
    from .format import DEPTH_SCALE, sample_paths

    ss = scene_seed(seed, scene_index)
    s_scene, s_cam, _ = ss.spawn(3)
    scene = generate_room(np.random.default_rng(s_scene), seed=int(ss.generate_state(1)[0]))
    caster = MeshRaycaster(scene.vertices, scene.triangles, object_ids=scene.object_ids,
                           corner_normals=scene.corner_normals, nthreads=RAYCAST_THREADS)
    poses = sample_camera_poses(scene, np.random.default_rng(s_cam), views, caster=caster,
                                intrinsics=synth_intrinsics(*size))
    records = []
    for k, T in enumerate(poses):
        name = f"s{scene_index:05d}_v{k:03d}"
        p = sample_paths(out_dir, name, color_ext="png")
        raw = read_depth(p["raw"], scale=DEPTH_SCALE)
        depth = read_depth(p["depth"], scale=DEPTH_SCALE)
        records.append({"name": name, "split": split, "scene": scene_index, "view": k,
                        "pose": np.round(T, 9).tolist(),
                        "hole_fraction": round(float((raw == 0).mean()), 5),
                        "unobserved_fraction": round(float((make_mask(raw, depth) == 2).mean()), 5)})
    return scene_index, records, len(scene.triangles), len(scene.materials)


def _work(job):
    out_dir, seed, scene_index, views, size, sensor, split = job[:7]
    resume = len(job) > 7 and job[7]
    photo = job[8] if len(job) > 8 else None  # (folders, fraction, patches, seed) or None
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if resume and _scene_done(out_dir, scene_index, views):
        return _records_from_disk(out_dir, seed, scene_index, views, size, split)
    photos, fraction = None, 0.0
    if photo is not None:
        from ..render.photo import load_patches

        folders, fraction, n_patches, photo_seed = photo
        photos = load_patches(tuple(folders), n=n_patches, seed=photo_seed)
    scene, vs = render_scene_views(seed, scene_index, views=views, size=size, sensor=sensor, photos=photos,
                                   photo_fraction=fraction)
    records = []
    for k, v in enumerate(vs):
        name = f"s{scene_index:05d}_v{k:03d}"
        raw, depth = write_sample(out_dir, name, color=v.color, raw=v.raw, depth=v.depth, normals=v.normals,
                                  boundary=v.boundary, color_ext="png", png_compression=PNG_COMPRESSION)
        records.append({"name": name, "split": split, "scene": scene_index, "view": k,
                        "pose": np.round(v.pose, 9).tolist(),
                        "hole_fraction": round(float((raw == 0).mean()), 5),
                        "unobserved_fraction": round(float((make_mask(raw, depth) == 2).mean()), 5)})
    return scene_index, records, len(scene.triangles), len(scene.materials)


#: What a synth build was started with (written before its first scene): a --resume with other arguments would
#: mix the old scenes' images with the new arguments' manifest.
BUILD_RECORD = "build.json"


def _check_or_write_build_record(out: Path, record: dict, *, resume: bool) -> None:
    """Write ``out/build.json``; on ``resume``, InputError when the folder was started with other arguments
    (each named). Dead processes' temporary files are removed first (a run killed by SIGKILL)."""
    from ..io.atomic import remove_stale_temporaries, write_text

    path = out / BUILD_RECORD
    if resume:
        for sub in [out] + [d for d in out.iterdir() if d.is_dir()]:
            remove_stale_temporaries(sub)
        if path.is_file():
            old = json.loads(path.read_text())
            diff = [k for k in record if old.get(k) != record[k]]
            if diff:
                raise InputError(f"{out} was started with other arguments: "
                                 + "; ".join(f"{k} {old.get(k)!r}, now {record[k]!r}" for k in diff)
                                 + ": --resume continues a build with the same ones (or --overwrite starts over)")
            return
    write_text(path, json.dumps(record, indent=1))


def build_synth_dataset(out_dir, *, n_scenes: int, views_per_scene: int, seed: int, size: tuple[int, int] = (320, 256),
                        sensor: str = "kinect-v1", workers: int = 2, val_scenes: int = 0,
                        resume: bool = False, progress: bool = True, engine: str = "local",
                        address: str | None = None, photo_textures=None, photo_fraction: float = 0.6,
                        photo_patches: int = 256) -> dict:
    """Write ``n_scenes * views_per_scene`` synthetic samples and the manifest.

    Args:
        out_dir: dataset folder (created).
        n_scenes, views_per_scene: how many.
        seed: master seed; scene i uses ``SeedSequence([seed, i])``.
        size: (width, height) pixels.
        sensor: sensor preset name for the raw depth.
        workers: processes (scenes are distributed; the output does not depend on this).
        val_scenes: the last ``val_scenes`` scenes form the "val" split.
        resume: keep scenes whose files are all on disk (from an interrupted run with the same arguments) and
            render only the others; the result is byte-identical to an uninterrupted run.
        engine: "local" (``workers`` processes here) or "ray" (``workers`` Ray actors, one scene per task, on
            the cluster at ``address``; depthfill.engines): the same files either way.
        photo_textures: folders of real color frames (or depthfill datasets: their ``color/``) to cut
            ``photo_patches`` 64x64 photo textures from (depthfill.render.photo); None = procedural textures
            only. Never give the frames of a room a model will be scored on.
        photo_fraction: the probability that an object wears a photo texture.

    Returns:
        stats: views, seconds, views per second, mean hole fraction.
    """
    out = Path(out_dir)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be a whole number >= 0 (--seed), got {seed!r}")
    if not 0.0 <= photo_fraction <= 1.0 or photo_patches < 1:
        raise InputError(f"--photo-fraction must be in [0, 1] and --photo-patches >= 1, got {photo_fraction}, "
                         f"{photo_patches}")
    for name, v in (("n_scenes", n_scenes), ("views_per_scene", views_per_scene)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise InputError(f"{name} must be a whole number >= 1, got {v!r}")
    from .._checks import check_pixel_pair

    size = check_pixel_pair(size, "size (width, height)")
    out.mkdir(parents=True, exist_ok=True)
    photo = None
    if photo_textures:
        from ..render.photo import texture_images

        folders = [photo_textures] if isinstance(photo_textures, (str, Path)) else list(photo_textures)
        folders = [str(Path(f).resolve()) for f in folders]
        texture_images(folders)  # fail here, before any worker starts, on a missing or empty folder
        photo = (tuple(folders), float(photo_fraction), int(photo_patches), int(seed))
    _check_or_write_build_record(out, {"scenes": int(n_scenes), "views_per_scene": int(views_per_scene),
                                       "seed": int(seed), "size": list(size), "sensor": sensor,
                                       "val_scenes": int(val_scenes),
                                       "photo_textures": None if photo is None else list(photo[:3])},
                                 resume=resume)
    jobs = [(str(out), int(seed), i, int(views_per_scene), size, sensor,
             "val" if i >= n_scenes - val_scenes else "train", bool(resume), photo) for i in range(n_scenes)]
    t0 = time.perf_counter()
    results = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_scenes * views_per_scene, desc="synth", unit="view")
    from ..engines import map_jobs

    # the same _work jobs on local processes or Ray actors (depthfill.engines); this process with one worker
    for i, ok, res in map_jobs(_work, jobs, engine=engine, workers=workers, address=address):
        if not ok:
            raise InputError(f"synth: scene {i} failed: {res} ({type(res).__name__})")
        idx, rec, nt, no = res
        results[idx] = (rec, nt, no)
        if bar:
            bar.update(len(rec))
    if bar:
        bar.close()
    seconds = time.perf_counter() - t0
    samples = [r for i in range(n_scenes) for r in results[i][0]]
    holes = [r["hole_fraction"] for r in samples]
    stats = {"views": len(samples), "scenes": n_scenes, "seconds": round(seconds, 2),
             "views_per_second": round(len(samples) / max(seconds, 1e-9), 2),
             "hole_fraction_mean": float(np.mean(holes)), "hole_fraction_p10_p50_p90":
                 [float(x) for x in np.percentile(holes, [10, 50, 90])],
             "triangles_per_scene_mean": float(np.mean([results[i][1] for i in range(n_scenes)])),
             "objects_per_scene_mean": float(np.mean([results[i][2] for i in range(n_scenes)]))}
    write_manifest(out, kind="synth", intrinsics=synth_intrinsics(*size), samples=samples,
                   seeds={"master": int(seed), "scene_seed": "numpy SeedSequence([master, scene_index])"},
                   color_ext="png", source={"generator": "depthfill.render.scene.generate_room", "sensor": sensor,
                                            "photo_textures": None if photo is None else
                                            {"folders": list(photo[0]), "fraction": photo[1], "patches": photo[2]}},
                   stats={k: v for k, v in stats.items() if k not in ("seconds", "views_per_second")},
                   extra={"size": list(size), "views_per_scene": views_per_scene, "val_scenes": val_scenes})
    return stats
