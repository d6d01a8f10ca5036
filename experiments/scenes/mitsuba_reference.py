#!/usr/bin/env python3
"""Independent reference data for the project's OBJ scenes, computed with Mitsuba 3.

This script is never a run-time dependency of the Rust crate and CI does not run
it. It needs Python 3, numpy and Mitsuba 3 (tested with 3.9.1, variant
``llvm_ad_rgb``; ``scalar_rgb`` is a slow fallback).

Usage::

    python3 experiments/scenes/mitsuba_reference.py experiments/scenes/<scene>/<scene>.obj [more.obj ...]
        [--surface-samples N] [--spp N] [--passes K] [--size WxH] [--seed S] [--out-dir DIR]
    python3 experiments/scenes/mitsuba_reference.py --all      # every experiments/scenes/*/*.obj

For each OBJ it writes, into ``<obj folder>/reference/`` (or ``--out-dir``):

* ``mitsuba.json``: a run record in the project's schema (``radiosity compare``
  reads it): per surface, in order of first appearance in the OBJ, its area, its
  area-mean outgoing radiance and the standard error of that mean (``stderr``);
* ``mitsuba.exr``: the camera's image, linear RGB radiance (float32), the mean
  of K independent passes;
* ``mitsuba_stderr.exr``: per pixel and channel, the standard error of that
  mean (standard deviation of the K pass means / sqrt(K)).

Scene conventions (the project's, see src/scene/obj.rs): each ``o``/``g`` name
is a surface (the same name again continues it); faces are planar convex
polygons, counter-clockwise seen from the lit side, normal =
normalize((v1-v0) x (v2-v0)); MTL ``Kd`` is the diffuse reflectance (absent:
0.5), ``Ke`` the one-sided emitted radiance (absent: 0). Every surface is a
one-sided Lambertian reflector (black from behind), every emitter emits along
the normal only; rays that leave the scene see black. The camera is the OBJ's
``# Camera: eye (..), look-at (..), up (..), vertical fov F deg.`` comment.

Per-surface estimator: L_s = Le_s + rho_s/pi * E_s with E_s the area-mean
irradiance; at points uniform by area, E = (direct, by emitter sampling with a
shadow ray) + pi * (radiance of Mitsuba's ``path`` integrator along one
cosine-weighted ray, minus the emission of the surface that ray hits first).
``--check-split`` also runs the brute-force estimator (the full path radiance
along cosine-weighted rays, emission at the first hit included) and prints
z-scores, which checks that the direct/indirect split is unbiased.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import re
import sys
import time

import numpy as np

mi = None  # the mitsuba module, imported by setup_mitsuba()
dr = None  # drjit

SCRIPT_DIR = os.path.dirname(os.path.abspath(__file__))
DEFAULT_KD = 0.5
DEFAULT_SIZE = (256, 256)
DEFAULT_SPP = 1024
DEFAULT_PASSES = 16
TARGET_REL_STDERR = 1e-3
BATCH = 1 << 18
MIN_SAMPLES = 1 << 19
MAX_SAMPLES = 1 << 23
MAX_IMAGE_LANES = 1 << 21


def log(msg: str) -> None:
    print(msg, flush=True)


# --------------------------------------------------------------------------------------
# OBJ + MTL
# --------------------------------------------------------------------------------------

class ObjData:
    """What the OBJ file holds, as the project's loader reads it."""

    def __init__(self):
        self.vertices: list[tuple[float, float, float]] = []
        self.surfaces: list[str] = []          # names, in order of first face
        self.faces: list[tuple[int, str | None, list[int]]] = []  # (surface, material, 0-based verts)
        self.mtllibs: list[str] = []
        self.camera: dict | None = None


def parse_camera(comment: str) -> dict | None:
    """``# Camera: eye (x, y, z), look-at (x, y, z), up (x, y, z), vertical fov F deg``."""
    body = comment.lstrip('#').strip()
    if not body.startswith('Camera:'):
        return None
    rest = body[len('Camera:'):]

    def triple(key):
        i = rest.find(key)
        if i < 0:
            return None
        m = re.match(r'\s*\(([^)]*)\)', rest[i + len(key):])
        if not m:
            return None
        try:
            v = [float(s) for s in m.group(1).split(',')]
        except ValueError:
            return None
        return v if len(v) == 3 else None

    eye = triple('eye')
    look_at = triple('look-at') or triple('look_at')
    if eye is None or look_at is None or eye == look_at:
        return None
    up = triple('up') or [0.0, 1.0, 0.0]
    fov = 45.0
    i = rest.find('fov')
    if i >= 0:
        words = rest[i + 3:].split()
        if words:
            try:
                fov = float(words[0].rstrip('°,'))
            except ValueError:
                pass
    if not fov > 0:
        return None
    return {'eye': eye, 'look_at': look_at, 'up': up, 'fov': fov}


def parse_obj(path: str) -> ObjData:
    obj = ObjData()
    name = 'unnamed_object'
    material = None
    index = {}
    n_vt = n_vn = 0
    with open(path, encoding='utf-8') as f:
        for lineno, raw in enumerate(f, 1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith('#'):
                if obj.camera is None:
                    obj.camera = parse_camera(line)
                continue
            words = line.split()
            key = words[0]
            if key == 'v':
                x = [float(w) for w in words[1:]]
                w = x[3] if len(x) == 4 else 1.0
                if len(x) < 3 or w == 0:
                    raise ValueError(f'{path}:{lineno}: bad vertex')
                obj.vertices.append((x[0] / w, x[1] / w, x[2] / w))
            elif key == 'vt':
                n_vt += 1
            elif key == 'vn':
                n_vn += 1
            elif key == 'f':
                verts = []
                for token in words[1:]:
                    i = int(token.split('/')[0])
                    r = len(obj.vertices) + i + 1 if i < 0 else i
                    if i == 0 or r < 1 or r > len(obj.vertices):
                        raise ValueError(f'{path}:{lineno}: vertex index {i} out of range')
                    verts.append(r - 1)
                if len(verts) < 3:
                    raise ValueError(f'{path}:{lineno}: a face needs 3 vertices')
                if name not in index:
                    index[name] = len(obj.surfaces)
                    obj.surfaces.append(name)
                obj.faces.append((index[name], material, verts))
            elif key in ('o', 'g'):
                name = line[1:].strip() or 'unnamed_object'
            elif key == 'usemtl':
                material = line.split(' ', 1)[1].strip() if ' ' in line else None
            elif key == 'mtllib':
                if ' ' in line:
                    obj.mtllibs.append(line.split(' ', 1)[1].strip())
    return obj


def parse_mtl(path: str) -> dict[str, dict]:
    out: dict[str, dict] = {}
    cur = None
    with open(path, encoding='utf-8') as f:
        for raw in f:
            line = raw.strip()
            words = line.split()
            if not words or words[0].startswith('#'):
                continue
            if words[0] == 'newmtl':
                cur = line[6:].strip()
                out[cur] = {'Kd': [DEFAULT_KD] * 3, 'Ke': [0.0] * 3}
            elif words[0] in ('Kd', 'Ke') and cur is not None:
                out[cur][words[0]] = [float(w) for w in words[1:4]]
    return out


class Surface:
    """One surface: its triangles (float64) with each triangle's material."""

    def __init__(self, name):
        self.name = name
        self.tris: list = []     # (3, 3) arrays
        self.kd: list = []
        self.ke: list = []

    def finish(self):
        t = np.array(self.tris, dtype=np.float64).reshape(-1, 3, 3)
        self.tris = t
        self.kd = np.array(self.kd, dtype=np.float64).reshape(-1, 3)
        self.ke = np.array(self.ke, dtype=np.float64).reshape(-1, 3)
        cross = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        norm = np.linalg.norm(cross, axis=1)
        self.tri_area = 0.5 * norm
        self.normals = cross / np.maximum(norm, 1e-300)[:, None]
        self.area = float(self.tri_area.sum())
        self.cdf = np.cumsum(self.tri_area)


def load_scene(obj_path: str):
    """Surfaces (in the project's order) and one mesh per (surface, material)."""
    obj = parse_obj(obj_path)
    materials: dict[str, dict] = {}
    for lib in obj.mtllibs:
        p = os.path.join(os.path.dirname(obj_path), lib)
        if os.path.exists(p):
            materials.update(parse_mtl(p))
        else:
            log(f'warning: {obj_path}: mtllib {lib} not found')
    default = {'Kd': [DEFAULT_KD] * 3, 'Ke': [0.0] * 3}
    missing = set()
    V = np.array(obj.vertices, dtype=np.float64).reshape(-1, 3)
    surfaces = [Surface(n) for n in obj.surfaces]
    groups: dict[tuple[int, str], list] = {}
    for s, mat_name, verts in obj.faces:
        mat = materials.get(mat_name) if mat_name is not None else None
        if mat is None:
            if mat_name not in missing:
                log(f'warning: {obj_path}: material {mat_name!r} missing; using Kd 0.5')
                missing.add(mat_name)
            mat, mat_name = default, '<default>'
        p = V[verts]
        for k in range(1, len(verts) - 1):      # fan triangulation
            tri = np.stack([p[0], p[k], p[k + 1]])
            a = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
            if not a > 0:
                continue
            surfaces[s].tris.append(tri)
            surfaces[s].kd.append(mat['Kd'])
            surfaces[s].ke.append(mat['Ke'])
            groups.setdefault((s, mat_name), []).append(tri)
    for s in surfaces:
        s.finish()
    meshes = []
    for (s, mat_name), tris in groups.items():
        mat = materials.get(mat_name, default)
        meshes.append({'name': f'{surfaces[s].name}:{mat_name}',
                       'tris': np.array(tris, dtype=np.float64),
                       'kd': mat['Kd'], 'ke': mat['Ke']})
    return obj, surfaces, meshes


# --------------------------------------------------------------------------------------
# Mitsuba
# --------------------------------------------------------------------------------------

LLVM_SMOKE_TEST = """
import mitsuba as mi, drjit as dr
mi.set_variant({variant!r})
x = dr.arange(mi.Float, 100) / 100
y = dr.maximum(x - 0.5, 0) + mi.warp.square_to_cosine_hemisphere(mi.Point2f(x, x)).z
dr.eval(y)
print(float(dr.sum(y)[0] if dr.is_array_v(dr.sum(y)) else dr.sum(y)))
"""


def pick_libllvm() -> None:
    """Dr.Jit needs libLLVM >= 16 (LLVM 15 aborts with "Cannot select: fmaximum"):
    point DRJIT_LIBLLVM_PATH at the newest one installed, unless it is set."""
    if os.environ.get('DRJIT_LIBLLVM_PATH'):
        return
    best = None
    for d in ('/usr/lib/x86_64-linux-gnu', '/usr/lib/aarch64-linux-gnu', '/usr/lib64', '/usr/lib',
              '/usr/local/lib'):
        for p in glob.glob(os.path.join(d, 'libLLVM*.so*')) + \
                glob.glob(os.path.join(d, 'llvm-*', 'lib', 'libLLVM*.so*')):
            m = re.search(r'libLLVM[-.](?:so\.)?(\d+)', os.path.basename(p))
            if m and int(m.group(1)) >= 16 and (best is None or int(m.group(1)) > best[0]):
                best = (int(m.group(1)), p)
    if best:
        os.environ['DRJIT_LIBLLVM_PATH'] = best[1]


def setup_mitsuba(variant: str) -> str:
    global mi, dr
    import subprocess
    if variant.startswith('llvm'):
        pick_libllvm()
        # A JIT back end that cannot compile aborts the process, so try it in a child first.
        r = subprocess.run([sys.executable, '-c', LLVM_SMOKE_TEST.format(variant=variant)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            why = (r.stderr.strip().splitlines() or ['?'])[0][:200]
            log(f'warning: Mitsuba variant {variant} does not work here ({why}; '
                f'DRJIT_LIBLLVM_PATH={os.environ.get("DRJIT_LIBLLVM_PATH")}; install libLLVM >= 16, '
                f'e.g. apt-get install libllvm19); falling back to scalar_rgb (the per-surface '
                f'estimates then loop in Python, ~0.3 ms a point: pass a small --surface-samples)')
            variant = 'scalar_rgb'
    import mitsuba
    import drjit
    mi, dr = mitsuba, drjit
    mi.set_variant(variant)
    return mi.variant()


def is_vector() -> bool:
    return not mi.variant().startswith('scalar')


def make_mesh(m):
    tris = m['tris'].astype(np.float32)
    nf = len(tris)
    props = mi.Properties()
    props['bsdf'] = mi.load_dict({'type': 'diffuse',
                                  'reflectance': {'type': 'rgb', 'value': list(map(float, m['kd']))}})
    if max(m['ke']) > 0:
        props['emitter'] = mi.load_dict({'type': 'area',
                                         'radiance': {'type': 'rgb', 'value': list(map(float, m['ke']))}})
    mesh = mi.Mesh(m['name'], 3 * nf, nf, props, has_vertex_normals=False, has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params['vertex_positions'] = mi.Float(tris.reshape(-1)) if is_vector() \
        else [float(x) for x in tris.reshape(-1)]
    params['faces'] = mi.UInt32(np.arange(3 * nf, dtype=np.uint32)) if is_vector() \
        else list(range(3 * nf))
    params.update()
    return mesh


def build_mitsuba_scene(meshes, camera, size, spp_per_render):
    d = {'type': 'scene',
         'integrator': {'type': 'path', 'max_depth': -1}}
    if camera is not None:
        w, h = size
        d['sensor'] = {
            'type': 'perspective',
            'fov_axis': 'y',
            'fov': float(camera['fov']),
            'to_world': mi.ScalarTransform4f().look_at(origin=camera['eye'], target=camera['look_at'],
                                                       up=camera['up']),
            'sampler': {'type': 'independent', 'sample_count': int(spp_per_render)},
            'film': {'type': 'hdrfilm', 'width': int(w), 'height': int(h),
                     'rfilter': {'type': 'box'}, 'pixel_format': 'rgb',
                     'component_format': 'float32'},
        }
    for i, m in enumerate(meshes):
        d[f'mesh_{i:04d}'] = make_mesh(m)
    return mi.load_dict(d)


def seed32(*parts) -> int:
    return int(np.random.SeedSequence([int(p) & 0xffffffff for p in parts]).generate_state(1)[0])


# --------------------------------------------------------------------------------------
# Per-surface estimates
# --------------------------------------------------------------------------------------

def sample_points(surf: Surface, n: int, rng: np.random.Generator):
    u = rng.random(n) * surf.cdf[-1]
    t = np.minimum(np.searchsorted(surf.cdf, u, side='right'), len(surf.cdf) - 1)
    r1 = np.sqrt(rng.random(n))
    r2 = rng.random(n)
    tri = surf.tris[t]
    p = (1 - r1)[:, None] * tri[:, 0] + (r1 * (1 - r2))[:, None] * tri[:, 1] \
        + (r1 * r2)[:, None] * tri[:, 2]
    return p, surf.normals[t], t


def mi_batch_vector(scene, sampler, P, N, seed):
    """Per point: direct irradiance E_d, path radiance L along a cosine ray and
    the emission Le_hit of that ray's first hit; numpy arrays (n, 3)."""
    n = len(P)
    sampler.seed(dr.opaque(mi.UInt32, seed), n)
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.p = mi.Point3f(P.T.astype(np.float32))
    si.n = mi.Normal3f(N.T.astype(np.float32))
    si.sh_frame = mi.Frame3f(si.n)
    si.wi = mi.Vector3f(0, 0, 1)
    si.t = mi.Float(0)
    # direct: emitter sampling with a shadow ray; spec = Le / pdf (solid angle)
    ds, spec = scene.sample_emitter_direction(si, sampler.next_2d(), True)
    cos = dr.dot(si.n, ds.d)
    ok = (cos > 0) & (ds.pdf > 0) & dr.all(dr.isfinite(spec))
    e_d = dr.select(ok, spec * cos, mi.Color3f(0))
    # indirect: one cosine-weighted ray
    d = si.sh_frame.to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d()))
    ray = si.spawn_ray(d)
    L, _, _ = scene.integrator().sample(scene, sampler, mi.RayDifferential3f(ray))
    hit = scene.ray_intersect(ray)
    le_hit = hit.emitter(scene).eval(hit, hit.is_valid())
    le_hit = dr.select(hit.is_valid(), le_hit, mi.Color3f(0))
    dr.eval(e_d, L, le_hit)
    return (np.array(e_d, dtype=np.float64).T, np.array(L, dtype=np.float64).T,
            np.array(le_hit, dtype=np.float64).T)


def mi_batch_scalar(scene, sampler, P, N, seed):
    n = len(P)
    out = np.zeros((3, n, 3))
    for k in range(n):
        sampler.seed(seed32(seed, k), 1)
        si = mi.SurfaceInteraction3f()
        si.p = mi.Point3f(*map(float, P[k]))
        si.n = mi.Normal3f(*map(float, N[k]))
        si.sh_frame = mi.Frame3f(si.n)
        si.wi = mi.Vector3f(0, 0, 1)
        si.t = 0.0
        ds, spec = scene.sample_emitter_direction(si, sampler.next_2d(), True)
        cos = dr.dot(si.n, ds.d)
        if cos > 0 and ds.pdf > 0 and all(math.isfinite(x) for x in spec):
            out[0, k] = np.array(spec) * cos
        d = si.sh_frame.to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d()))
        ray = si.spawn_ray(d)
        L, _, _ = scene.integrator().sample(scene, sampler, mi.RayDifferential3f(ray))
        out[1, k] = np.array(L)
        hit = scene.ray_intersect(ray)
        if hit.is_valid() and hit.emitter(scene) is not None:
            out[2, k] = np.array(hit.emitter(scene).eval(hit))
    return out[0], out[1], out[2]


class Moments:
    """Running mean and M2 (Chan's merge) of per-sample vectors, float64."""

    def __init__(self, dim):
        self.n = 0
        self.mean = np.zeros(dim)
        self.m2 = np.zeros(dim)

    def add(self, x):
        nb = len(x)
        if nb == 0:
            return
        mb = x.mean(axis=0)
        m2b = ((x - mb) ** 2).sum(axis=0)
        n = self.n + nb
        delta = mb - self.mean
        self.mean = self.mean + delta * (nb / n)
        self.m2 = self.m2 + m2b + delta ** 2 * (self.n * nb / n)
        self.n = n

    def stderr(self):
        if self.n < 2:
            return np.full_like(self.mean, np.inf)
        return np.sqrt(self.m2 / (self.n - 1) / self.n)


def surface_estimate(scene, surf: Surface, s_index: int, args, brute=False):
    """Mean outgoing radiance of one surface: (mean, stderr, samples, relative
    stderr of the channel sum)."""
    batch_fn = mi_batch_vector if is_vector() else mi_batch_scalar
    batch = args.batch if is_vector() else min(args.batch, 4096)
    mo = Moments(4)  # r, g, b, r+g+b
    if surf.area <= 0:
        return np.zeros(3), np.zeros(3), 0, 0.0
    fixed = args.surface_samples
    b = 0
    stream = 1 if brute else 0
    while True:
        n_done = mo.n
        if fixed:
            if n_done >= fixed:
                break
            nb = min(batch, fixed - n_done)
        else:
            if n_done >= args.min_samples:
                mean, se = mo.mean[3], mo.stderr()[3]
                if (mean > 0 and se / mean <= args.target) or (mean == 0 and se == 0):
                    break
            if n_done >= args.max_samples:
                break
            nb = min(batch, args.max_samples - n_done)
        rng = np.random.default_rng([args.seed, stream, s_index, b])
        P, N, t = sample_points(surf, nb, rng)
        e_d, L, le_hit = batch_fn(scene, args.sampler, P, N, seed32(args.seed, stream, s_index, b))
        kd, ke = surf.kd[t], surf.ke[t]
        if brute:
            x = ke + kd * L
        else:
            x = ke + kd * (e_d / math.pi + (L - le_hit))
        mo.add(np.concatenate([x, x.sum(axis=1, keepdims=True)], axis=1))
        b += 1
    total, se_total = mo.mean[3], mo.stderr()[3]
    rel = se_total / total if total > 0 else 0.0
    return mo.mean[:3], mo.stderr()[:3], mo.n, rel


# --------------------------------------------------------------------------------------
# Image
# --------------------------------------------------------------------------------------

def render_image(scene, args):
    """Mean image and per-pixel stderr over K passes, numpy float64 (H, W, 3)."""
    w, h = args.size
    k = args.passes
    spp_pass = max(1, math.ceil(args.spp / k))
    renders = max(1, math.ceil(w * h * spp_pass / MAX_IMAGE_LANES)) if is_vector() else 1
    while spp_pass % renders:
        renders += 1
    spp_render = spp_pass // renders
    mo = Moments((h, w, 3))
    for p in range(k):
        acc = np.zeros((h, w, 3))
        for r in range(renders):
            img = mi.render(scene, spp=spp_render, seed=seed32(args.seed, 2, p, r))
            acc += np.array(img, dtype=np.float64)[..., :3]
        mo.add((acc / renders)[None])
    return mo.mean, mo.stderr(), spp_pass * k, spp_render, renders


# --------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------

def tmp_name(path, ext=''):
    d, name = os.path.split(path)
    return os.path.join(d, f'.{name}.tmp{os.getpid()}{ext}')


def write_json_atomic(path, obj):
    tmp = tmp_name(path)
    with open(tmp, 'w', encoding='utf-8') as f:
        json.dump(obj, f, indent=2)
        f.write('\n')
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_exr_atomic(path, img):
    tmp = tmp_name(path, '.exr')
    bmp = mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32), mi.Bitmap.PixelFormat.RGB)
    bmp.write(tmp, mi.Bitmap.FileFormat.OpenEXR)
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------------------

def run_scene(obj_path, out_dir, args):
    t0 = time.perf_counter()
    stem = os.path.splitext(os.path.basename(obj_path))[0]
    obj, surfaces, meshes = load_scene(obj_path)
    log(f'== {stem}: {len(surfaces)} surfaces, {sum(len(s.tris) for s in surfaces)} triangles, '
        f'{len(meshes)} meshes')
    w, h = args.size
    spp_pass = max(1, math.ceil(args.spp / args.passes))
    renders = max(1, math.ceil(w * h * spp_pass / MAX_IMAGE_LANES)) if is_vector() else 1
    while spp_pass % renders:
        renders += 1
    scene = build_mitsuba_scene(meshes, obj.camera if not args.no_image else None, args.size,
                                spp_pass // renders)
    args.sampler = mi.load_dict({'type': 'independent'})
    t_setup = time.perf_counter() - t0

    # per-surface means
    t1 = time.perf_counter()
    records = []
    log(f'{"surface":<22} {"samples":>9} {"radiance (r, g, b)":>32} {"rel. stderr":>12} {"s":>7}')
    for i, surf in enumerate(surfaces):
        ts = time.perf_counter()
        mean, se, n, rel = surface_estimate(scene, surf, i, args)
        # rel: the relative stderr of the channel sum (what the stopping rule looks at)
        log(f'{surf.name:<22} {n:>9} {mean[0]:>10.5f} {mean[1]:>10.5f} {mean[2]:>10.5f} '
            f'{100 * rel:>11.3f}% {time.perf_counter() - ts:>7.1f}')
        records.append({'name': surf.name, 'area': surf.area,
                        'radiance': [float(x) for x in mean],
                        'stderr': [float(x) for x in se],
                        'samples': int(n), 'rel_stderr_sum': float(rel)})
    t_surf = time.perf_counter() - t1

    check = None
    if args.check_split:
        check = split_check(scene, surfaces, records, args)

    # image
    t2 = time.perf_counter()
    image = None
    if args.no_image:
        pass
    elif obj.camera is None:
        log(f'warning: {obj_path} has no "# Camera:" comment; no image')
    else:
        mean, se, spp_total, spp_render, renders = render_image(scene, args)
        image = (mean, se)
        log(f'image {w}x{h}, {args.passes} passes x {spp_total // args.passes} spp '
            f'({renders} renders of {spp_render} spp each) in {time.perf_counter() - t2:.1f} s')
    t_img = time.perf_counter() - t2 if image is not None else 0.0

    os.makedirs(out_dir, exist_ok=True)
    total = time.perf_counter() - t0
    fixed = args.surface_samples
    params = {
        'variant': mi.variant(),
        'mitsuba_version': mi.__version__,
        'surface_samples': int(fixed) if fixed else int(max(r['samples'] for r in records)),
        'surface_samples_min': int(min(r['samples'] for r in records)),
        'adaptive': not fixed,
        'target_rel_stderr': None if fixed else args.target,
        'max_surface_samples': None if fixed else args.max_samples,
        'spp': int(spp_pass * args.passes),
        'passes': int(args.passes),
        'seed': int(args.seed),
        'size': [int(w), int(h)],
        'integrator': 'path (max_depth -1, rr_depth 5)',
        'estimator': ('L = Le + rho/pi * (E_direct + pi * L_indirect): E_direct by emitter '
                      'sampling with a shadow ray at area-uniform points, L_indirect = path '
                      'radiance along one cosine-weighted ray minus the emission of its first '
                      'hit; image: mean of the passes, stderr = std of pass means / sqrt(passes)'),
    }
    if image is None:
        params['spp'] = 0
        params['passes'] = 0
    record = {
        'scene': stem,
        'method': 'mitsuba3',
        'params': params,
        'stats': {'elements': 0, 'leaves': 0, 'links': 0, 'link_bytes': 0,
                  'form_factor_evals': 0, 'rays': 0, 'iterations': 0,
                  'seconds': {'setup': t_setup, 'refine': 0.0, 'solve': 0.0, 'total': total},
                  'surface_seconds': t_surf, 'image_seconds': t_img},
        'surfaces': records,
        'history': [],
    }
    if check is not None:
        record['split_check'] = check
    if image is not None:
        write_exr_atomic(os.path.join(out_dir, 'mitsuba.exr'), image[0])
        write_exr_atomic(os.path.join(out_dir, 'mitsuba_stderr.exr'), image[1])
    write_json_atomic(os.path.join(out_dir, 'mitsuba.json'), record)
    log(f'{stem}: setup {t_setup:.1f} s, surfaces {t_surf:.1f} s, image {t_img:.1f} s, '
        f'total {total:.1f} s -> {out_dir}')
    return record


def split_check(scene, surfaces, records, args):
    """Brute-force estimator (no emitter sampling), independent samples; z-scores."""
    log('split check: brute force (full path radiance along cosine rays, emission included)')
    log(f'{"surface":<22} {"samples":>9} {"brute force (r, g, b)":>32} {"max |z|":>8}')
    out = []
    worst = 0.0
    for i, (surf, rec) in enumerate(zip(surfaces, records)):
        mean, se, n, _ = surface_estimate(scene, surf, i, args, brute=True)
        a, sa = np.array(rec['radiance']), np.array(rec['stderr'])
        comb = np.sqrt(sa ** 2 + se ** 2)
        z = np.where(comb > 0, (a - mean) / np.where(comb > 0, comb, 1), 0.0)
        worst = max(worst, float(np.abs(z).max()))
        log(f'{surf.name:<22} {n:>9} {mean[0]:>10.5f} {mean[1]:>10.5f} {mean[2]:>10.5f} '
            f'{np.abs(z).max():>8.2f}')
        out.append({'name': surf.name, 'radiance': [float(x) for x in mean],
                    'stderr': [float(x) for x in se], 'samples': int(n),
                    'z': [float(x) for x in z]})
    log(f'split check: worst |z| = {worst:.2f} ({"ok" if worst <= 3 else "FAILED"}: must be <= 3)')
    return {'surfaces': out, 'worst_abs_z': worst}


def parse_size(s):
    m = re.fullmatch(r'(\d+)[xX](\d+)', s)
    if not m or int(m.group(1)) == 0 or int(m.group(2)) == 0:
        raise argparse.ArgumentTypeError(f'size {s!r} is not WxH (e.g. 256x256)')
    return int(m.group(1)), int(m.group(2))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('objs', nargs='*', help='OBJ files')
    ap.add_argument('--all', action='store_true', help='every experiments/scenes/*/*.obj')
    ap.add_argument('--surface-samples', type=int, default=0,
                    help='points per surface (default: adaptive, until the relative stderr of '
                         f'the channel sum is <= --target, at least {MIN_SAMPLES}, at most '
                         f'{MAX_SAMPLES})')
    ap.add_argument('--target', type=float, default=TARGET_REL_STDERR,
                    help='relative stderr the adaptive per-surface sampling aims at')
    ap.add_argument('--min-samples', type=int, default=MIN_SAMPLES)
    ap.add_argument('--max-samples', type=int, default=MAX_SAMPLES)
    ap.add_argument('--batch', type=int, default=BATCH, help='points per vectorised call')
    ap.add_argument('--spp', type=int, default=DEFAULT_SPP,
                    help='image samples per pixel in all (split over --passes)')
    ap.add_argument('--passes', type=int, default=DEFAULT_PASSES,
                    help='independent image passes for the stderr (>= 8)')
    ap.add_argument('--size', type=parse_size, default=DEFAULT_SIZE, help='image WxH')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--out-dir', help='output folder (default <obj folder>/reference; with '
                                      'several OBJs, OUT_DIR/<stem>)')
    ap.add_argument('--variant', default='llvm_ad_rgb')
    ap.add_argument('--no-image', action='store_true', help='per-surface means only')
    ap.add_argument('--check-split', action='store_true',
                    help='also run the brute-force estimator and print z-scores')
    args = ap.parse_args(argv)
    objs = list(args.objs)
    if args.all:
        objs += sorted(glob.glob(os.path.join(SCRIPT_DIR, '*', '*.obj')))
    if not objs:
        ap.error('give OBJ files or --all')
    if args.passes < 8:
        ap.error('--passes must be at least 8')
    if args.spp < args.passes:
        ap.error('--spp must be at least --passes')
    variant = setup_mitsuba(args.variant)
    log(f'Mitsuba {mi.__version__}, variant {variant}')
    t0 = time.perf_counter()
    for p in objs:
        stem = os.path.splitext(os.path.basename(p))[0]
        if args.out_dir:
            out = args.out_dir if len(objs) == 1 else os.path.join(args.out_dir, stem)
        else:
            out = os.path.join(os.path.dirname(os.path.abspath(p)), 'reference')
        run_scene(p, out, args)
    if len(objs) > 1:
        log(f'{len(objs)} scenes in {time.perf_counter() - t0:.1f} s')


if __name__ == '__main__':
    sys.exit(main())
