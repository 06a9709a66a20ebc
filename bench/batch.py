"""``xft batch`` at scale: ~500 glTF and USD assets, -j 1 vs -j 2 vs a bare peer loop.

Run: .venv/bin/python bench/batch.py [--files 500] [--repeat 3] [--dir out/bench_batch]

The workload is generated once (kept in ``--dir``, regenerated when its parameters or
this generator's version change; deterministic, seed 0): ``--files`` assets in ten
folders, 5k-50k triangles each (log-uniform), 40% ``.glb``, 20% ``.gltf`` (an external
``.bin`` and a PNG texture beside it), 30% ``.usdc``, 10% ``.usda``. Each asset has a
root node with a TRS, one to three child nodes each with a mesh (positions, normals,
UVs, 32-bit indices), one or two materials, and on every third asset a 256x256 texture
image. glTF files are written with pygltflib, USD with pxr (Y up, centimetres), the
arrays with numpy.

Timed, each the median of ``--repeat`` runs (outputs removed between runs, every run a
fresh process; a run's time is its wall time, start-up included):

- ``xft -j1`` / ``xft -j2``  ``xft batch DIR -o OUT --mode root --up-from Y --up-to Z
                             --units-from cm --units-to m --no-fsync`` at ``-j 1``, ``-j 2``
- ``xft -j1 fsync``          the same at -j 1 with the default flushes (for information)
- ``bare loop``              one process doing the same edit per file: pygltflib load, a
                             new root node with the matrix, save (external files copied);
                             pxr open, a transform op first on the default prim, the stage
                             metrics, export of the root layer
- ``bake -j2``               ``--mode bake`` at -j 2 (for information)
- start-up                   ``xft batch --help`` vs ``python -c "import numpy"``

Ratios printed: -j2 speed-up over -j1 (target >= 1.7 on a quiet machine with two free
cores), ours -j1 per file / bare loop per file (target <= 1.10; both leave flushing to
the OS) and ``batch --help`` minus ``import numpy`` (target <= 0.25 s). The outputs of
ours and of the bare loop are cross-checked on a sample (the same world matrices). Not a
test: on a shared machine the numbers are noisy, and -j 2 cannot scale when the second
core is busy; the load average is printed with the results, and so is what two processes
gain over one on a pure-Python loop in the same rounds (the machine's own ceiling), and
the -j 2 speed-up two free cores would give by the CPU seconds of the runs (-j 1's over
the part -j 2 cannot split, start-up, planning and pxr's import, plus half the rest;
conservative: on a mixed run the first worker edits glTF files while pxr is imported).
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import struct  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import zlib  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

VERSION = 1
KINDS = ["glb"] * 4 + ["gltf"] * 2 + ["usdc"] * 3 + ["usda"]
FOLDERS = 10
EDIT = ["--up-from", "Y", "--up-to", "Z", "--units-from", "cm", "--units-to", "m"]
#: The edit as a matrix (column vectors): +90 degrees about X, then cm -> m.
MATRIX = np.array(
    [[0.01, 0, 0, 0], [0, 0, -0.01, 0], [0, 0.01, 0, 0], [0, 0, 0, 1]], dtype=np.float64
)
HERE = Path(__file__).resolve().parent
XFT = str(Path(sys.executable).with_name("xft"))


# -- the workload ------------------------------------------------------------------------


def png_bytes(rgb: np.ndarray) -> bytes:
    """An 8-bit RGB PNG of ``rgb`` (h, w, 3), written with zlib (no imaging library)."""
    h, w, _ = rgb.shape
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rgb.reshape(h, w * 3)], axis=1)

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6))
        + chunk(b"IEND", b"")
    )


def texture(rng: np.random.Generator, size: int = 256) -> bytes:
    y, x = np.mgrid[0:size, 0:size]
    base = rng.integers(0, 256, 3)
    checker = (((x // 32) + (y // 32)) % 2)[..., None] * 60
    noise = rng.integers(0, 24, (size, size, 3))
    return png_bytes(np.clip(base + checker + noise, 0, 255).astype(np.uint8))


def grid_mesh(
    rng: np.random.Generator, triangles: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A bumpy sphere of about ``triangles`` triangles: positions (cm), unit normals, UVs
    (float32) and triangle indices (uint32), all as numpy arrays."""
    nu = max(8, int(np.sqrt(triangles)))
    nv = max(4, triangles // (2 * nu))
    u, v = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1))
    theta, phi = 2 * np.pi * u.ravel(), np.pi * (0.02 + 0.96 * v.ravel())
    direction = np.stack(
        [np.sin(phi) * np.cos(theta), np.cos(phi), np.sin(phi) * np.sin(theta)], axis=1
    )
    k = rng.integers(2, 7)
    radius = 20.0 + rng.uniform(0, 30) + 2.0 * np.sin(k * theta) * np.sin(k * phi)
    positions = (direction * radius[:, None]).astype(np.float32)
    normals = direction.astype(np.float32)
    uvs = np.stack([u.ravel(), v.ravel()], axis=1).astype(np.float32)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv))
    a = (j * (nu + 1) + i).ravel()
    b, c, d = a + 1, a + nu + 1, a + nu + 2
    faces = np.stack([np.stack([a, c, b], 1), np.stack([b, c, d], 1)], 1).reshape(-1, 3)
    return positions, normals, uvs, faces.astype(np.uint32)


def asset_spec(index: int) -> dict:
    """What asset ``index`` holds (deterministic)."""
    rng = np.random.default_rng([0, index])
    triangles = int(np.exp(rng.uniform(np.log(5000), np.log(50000))))
    parts = int(rng.integers(1, 4))
    return {
        "kind": KINDS[index % len(KINDS)],
        "name": f"asset_{index:04d}",
        "folder": f"lib_{(index // 3) % FOLDERS:02d}",
        "parts": [triangles // parts] * parts,
        "materials": int(rng.integers(1, 3)),
        "textured": index % 3 == 0,
        "trs": (rng.normal(size=3) * 50, rng.uniform(-180, 180), rng.uniform(0.5, 2.0)),
        "rng": rng,
    }


def write_gltf_asset(path: Path, spec: dict) -> None:
    import pygltflib as g

    rng = spec["rng"]
    blob = bytearray()
    views: list[g.BufferView] = []
    accessors: list[g.Accessor] = []

    def add(data: bytes, target: int | None) -> int:
        while len(blob) % 4:
            blob.append(0)
        views.append(g.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(data)))
        if target is not None:
            views[-1].target = target
        blob.extend(data)
        return len(views) - 1

    def accessor(arr: np.ndarray, kind: str, target: int, bounds: bool = False) -> int:
        ctype = g.UNSIGNED_INT if arr.dtype == np.uint32 else g.FLOAT
        acc = g.Accessor(
            bufferView=add(arr.tobytes(), target),
            componentType=ctype,
            count=len(arr) if kind != "SCALAR" else arr.size,
            type=kind,
        )
        if bounds:
            acc.min, acc.max = arr.min(0).tolist(), arr.max(0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    images, textures, samplers = [], [], []
    if spec["textured"]:
        png = texture(rng)
        if spec["kind"] == "glb":
            images.append(g.Image(bufferView=add(png, None), mimeType="image/png"))
        else:
            (path.parent / f"{spec['name']}_albedo.png").write_bytes(png)
            images.append(g.Image(uri=f"{spec['name']}_albedo.png"))
        samplers.append(g.Sampler(magFilter=9729, minFilter=9987, wrapS=10497, wrapT=10497))
        textures.append(g.Texture(source=0, sampler=0))
    materials = []
    for m in range(spec["materials"]):
        pbr = g.PbrMetallicRoughness(
            baseColorFactor=[*rng.uniform(0.2, 1.0, 3).tolist(), 1.0],
            metallicFactor=float(rng.uniform()),
            roughnessFactor=float(rng.uniform()),
        )
        if textures and m == 0:
            pbr.baseColorTexture = g.TextureInfo(index=0)
        materials.append(g.Material(name=f"mat_{m}", pbrMetallicRoughness=pbr))
    meshes, nodes = [], []
    for k, tris in enumerate(spec["parts"]):
        pos, nrm, uv, faces = grid_mesh(rng, tris)
        attrs = g.Attributes(
            POSITION=accessor(pos, "VEC3", g.ARRAY_BUFFER, bounds=True),
            NORMAL=accessor(nrm, "VEC3", g.ARRAY_BUFFER),
            TEXCOORD_0=accessor(uv, "VEC2", g.ARRAY_BUFFER),
        )
        prim = g.Primitive(
            attributes=attrs,
            indices=accessor(faces.reshape(-1), "SCALAR", g.ELEMENT_ARRAY_BUFFER),
            material=k % len(materials),
        )
        meshes.append(g.Mesh(name=f"part_{k}", primitives=[prim]))
        nodes.append(g.Node(name=f"part_{k}", mesh=k, translation=[float(40 * k), 0.0, 0.0]))
    t, angle, s = spec["trs"]
    half = np.radians(angle) / 2
    root = g.Node(
        name=spec["name"],
        translation=t.tolist(),
        rotation=[0.0, float(np.sin(half)), 0.0, float(np.cos(half))],
        scale=[s, s, s],
        children=list(range(len(nodes))),
    )
    nodes.append(root)
    gltf = g.GLTF2(
        asset=g.Asset(generator="xformtree bench/batch.py", version="2.0"),
        scene=0,
        scenes=[g.Scene(nodes=[len(nodes) - 1])],
        nodes=nodes,
        meshes=meshes,
        materials=materials,
        images=images,
        textures=textures,
        samplers=samplers,
        accessors=accessors,
        bufferViews=views,
        buffers=[g.Buffer(byteLength=len(blob))],
    )
    if spec["kind"] == "glb":
        gltf.set_binary_blob(bytes(blob))
        gltf.save_binary(str(path))
    else:
        (path.parent / f"{spec['name']}.bin").write_bytes(bytes(blob))
        gltf.buffers[0].uri = f"{spec['name']}.bin"
        gltf.save_json(str(path))


def write_usd_asset(path: Path, spec: dict) -> None:
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

    rng = spec["rng"]
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    root = UsdGeom.Xform.Define(stage, f"/{spec['name']}")
    stage.SetDefaultPrim(root.GetPrim())
    t, angle, s = spec["trs"]
    root.AddTranslateOp().Set(Gf.Vec3d(*t.tolist()))
    root.AddRotateYOp().Set(float(angle))
    root.AddScaleOp().Set(Gf.Vec3f(s, s, s))
    looks = UsdGeom.Scope.Define(stage, f"/{spec['name']}/Looks")
    materials = []
    for m in range(spec["materials"]):
        mat = UsdShade.Material.Define(stage, looks.GetPath().AppendChild(f"mat_{m}"))
        shader = UsdShade.Shader.Define(stage, mat.GetPath().AppendChild("surface"))
        shader.CreateIdAttr("UsdPreviewSurface")
        color = shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
        color.Set(Gf.Vec3f(*rng.uniform(0.2, 1.0, 3).tolist()))
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(rng.uniform()))
        if spec["textured"] and m == 0:
            png = f"{spec['name']}_albedo.png"
            (path.parent / png).write_bytes(texture(rng))
            tex = UsdShade.Shader.Define(stage, mat.GetPath().AppendChild("albedo"))
            tex.CreateIdAttr("UsdUVTexture")
            tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(f"./{png}"))
            out = tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
            color.ConnectToSource(out)
        surface = mat.CreateSurfaceOutput()
        surface.ConnectToSource(shader.ConnectableAPI(), "surface")
        materials.append(mat)
    for k, tris in enumerate(spec["parts"]):
        pos, nrm, uv, faces = grid_mesh(rng, tris)
        xf = UsdGeom.Xform.Define(stage, f"/{spec['name']}/part_{k}")
        xf.AddTranslateOp().Set(Gf.Vec3d(40.0 * k, 0.0, 0.0))
        mesh = UsdGeom.Mesh.Define(stage, xf.GetPath().AppendChild("geo"))
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pos))
        mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(nrm))
        mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.reshape(-1).astype(np.int32)))
        mesh.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(np.stack([pos.min(0), pos.max(0)])))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex
        )
        st.Set(Vt.Vec2fArray.FromNumpy(uv))
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(materials[k % len(materials)])
    stage.GetRootLayer().Save()


def generate(folder: Path, files: int) -> list[Path]:
    """The workload in ``folder/assets`` (made once; a stamp file says for what)."""
    stamp = folder / "stamp.json"
    want = {"version": VERSION, "files": files}
    assets = folder / "assets"
    paths = []
    for i in range(files):
        spec = asset_spec(i)
        paths.append(assets / spec["folder"] / f"{spec['name']}.{spec['kind']}")
    if stamp.exists() and json.loads(stamp.read_text()) == want:
        return paths
    shutil.rmtree(assets, ignore_errors=True)
    start = time.perf_counter()
    for i, path in enumerate(paths):
        spec = asset_spec(i)
        path.parent.mkdir(parents=True, exist_ok=True)
        if spec["kind"] in ("glb", "gltf"):
            write_gltf_asset(path, spec)
        else:
            write_usd_asset(path, spec)
    stamp.write_text(json.dumps(want))
    size = sum(p.stat().st_size for p in assets.rglob("*") if p.is_file())
    print(f"generated {files} assets ({size / 1e6:.0f} MB) in {time.perf_counter() - start:.1f} s")
    return paths


# -- the bare peer loop ------------------------------------------------------------------


def bare_loop(inputs: Path, outdir: Path) -> None:
    """The same root-mode edit per file with pygltflib and pxr, in this one process."""
    import pygltflib as g
    from pxr import Gf, Usd, UsdGeom

    column_major = [float(v) for v in MATRIX.T.reshape(16)]
    row_vectors = Gf.Matrix4d(*[float(v) for v in MATRIX.T.reshape(16)])
    for src in sorted(
        p for p in inputs.rglob("*") if p.suffix in (".glb", ".gltf", ".usdc", ".usda")
    ):
        dst = outdir / src.relative_to(inputs)
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.suffix in (".glb", ".gltf"):
            gltf = g.GLTF2().load(str(src))
            for scene in gltf.scenes:
                gltf.nodes.append(
                    g.Node(name="root", matrix=column_major, children=list(scene.nodes))
                )
                scene.nodes = [len(gltf.nodes) - 1]
            gltf.save(str(dst))
            if src.suffix == ".gltf":  # external buffers and images beside it
                for item in [*gltf.buffers, *gltf.images]:
                    if item.uri and not item.uri.startswith("data:"):
                        shutil.copyfile(src.parent / item.uri, dst.parent / item.uri)
        else:
            stage = Usd.Stage.Open(str(src))
            prim = UsdGeom.Xformable(stage.GetDefaultPrim())
            order = prim.GetOrderedXformOps()
            op = prim.AddTransformOp(opSuffix="bare")
            op.Set(row_vectors)
            prim.SetXformOpOrder([op, *order])
            UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
            UsdGeom.SetStageMetersPerUnit(stage, 1.0)
            stage.GetRootLayer().Export(str(dst))


# -- timing ------------------------------------------------------------------------------

#: Subprocesses may cache their byte code (a user's installed tool does), so start-up is
#: measured warm even where PYTHONDONTWRITEBYTECODE is set.
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _spin(n: int) -> float:
    start = time.perf_counter()
    x = 0
    for i in range(n):
        x += i
    return time.perf_counter() - start


def machine_speedup(n: int = 4_000_000) -> float:
    """What two processes gain over one right now on a pure-Python loop (the ceiling of
    any -j 2 speed-up on this machine at this moment)."""
    import multiprocessing

    start = time.perf_counter()
    _spin(n)
    _spin(n)
    serial = time.perf_counter() - start
    with multiprocessing.get_context("fork").Pool(2) as pool:
        start = time.perf_counter()
        pool.map(_spin, [n, n])
        parallel = time.perf_counter() - start
    return serial / parallel


def run(cmd: list[str], outdir: Path | None = None) -> tuple[float, float]:
    """Wall seconds and CPU seconds (user + system, the process and its workers)."""
    import resource

    if outdir is not None:
        shutil.rmtree(outdir, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=ENV)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return seconds, cpu


def median(cmd: list[str], repeat: int, outdir: Path | None = None) -> float:
    return statistics.median(run(cmd, outdir)[0] for _ in range(repeat))


def ours(inputs: Path, outdir: Path, *extra: str) -> list[str]:
    return [XFT, "batch", str(inputs), "-o", str(outdir), "--no-progress", *extra]


def world_matrices(path: Path) -> dict[str, np.ndarray]:
    """Every mesh's world matrix in an output, by its name, with the independent readers
    (pygltflib, pxr's XformCache)."""
    if path.suffix in (".glb", ".gltf"):
        import pygltflib as g

        gltf = g.GLTF2().load(str(path))

        def local(n: g.Node) -> np.ndarray:
            if n.matrix:
                return np.array(n.matrix, dtype=np.float64).reshape(4, 4).T
            x, y, z, w = n.rotation or (0, 0, 0, 1)
            r = np.array(
                [
                    [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
                ]
            )
            m = np.eye(4)
            m[:3, :3] = r * np.asarray(n.scale or (1, 1, 1))
            m[:3, 3] = n.translation or (0, 0, 0)
            return m

        out: dict[str, np.ndarray] = {}
        stack = [(i, np.eye(4)) for i in gltf.scenes[0].nodes]
        while stack:
            i, parent = stack.pop()
            node = gltf.nodes[i]
            w = parent @ local(node)
            if node.mesh is not None:
                out[node.name] = w
            stack.extend((c, w) for c in node.children or [])
        return out
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    cache = UsdGeom.XformCache()
    meters = UsdGeom.GetStageMetersPerUnit(stage)
    return {
        prim.GetParent().GetName(): np.array(cache.GetLocalToWorldTransform(prim)).T
        * np.array([meters] * 3 + [1.0])[:, None]  # rows scaled: points in metres
        for prim in stage.Traverse()
        if prim.IsA(UsdGeom.Mesh)
    }


def cross_check(paths: list[Path], inputs: Path, a: Path, b: Path) -> float:
    """Max |difference| of the world matrices of ours (``a``) and the bare loop's (``b``)
    on one file of each kind."""
    worst = 0.0
    for kind in ("glb", "gltf", "usdc", "usda"):
        src = next(p for p in paths if p.suffix == f".{kind}")
        mine, theirs = (
            world_matrices(a / src.relative_to(inputs)),
            world_matrices(b / src.relative_to(inputs)),
        )
        if sorted(mine) != sorted(theirs):
            raise SystemExit(f"{src}: different meshes: {sorted(mine)} vs {sorted(theirs)}")
        for name in mine:
            scale = max(1.0, float(np.abs(theirs[name]).max()))
            worst = max(worst, float(np.abs(mine[name] - theirs[name]).max()) / scale)
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dir", type=Path, default=HERE.parent / "out" / "bench_batch")
    ap.add_argument(
        "--bare", nargs=2, type=Path, metavar=("INPUTS", "OUTDIR"), help=argparse.SUPPRESS
    )
    args = ap.parse_args()
    if args.bare:
        bare_loop(*args.bare)
        return
    paths = generate(args.dir, args.files)
    inputs, out = args.dir / "assets", args.dir / "runs"
    n = len(paths)
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(f"{when}: {n} assets, median of {args.repeat} runs, load {os.getloadavg()[0]:.2f}")
    results: dict[str, float] = {}
    rounds = {
        "xft -j1": (ours(inputs, out / "j1", "--mode", "root", *EDIT, "--no-fsync"), out / "j1"),
        "xft -j2": (
            ours(inputs, out / "j2", "--mode", "root", *EDIT, "--no-fsync", "-j", "2"),
            out / "j2",
        ),
        "bare loop": (
            [sys.executable, __file__, "--bare", str(inputs), str(out / "bare")],
            out / "bare",
        ),
    }
    times: dict[str, list[float]] = {k: [] for k in rounds}
    cpus: dict[str, list[float]] = {k: [] for k in rounds}
    ceiling = []
    for _ in range(args.repeat):  # the measured commands take turns
        ceiling.append(machine_speedup())
        for key, (cmd, folder) in rounds.items():
            seconds, cpu = run(cmd, folder)
            times[key].append(seconds)
            cpus[key].append(cpu)
    results = {k: statistics.median(v) for k, v in times.items()}
    cpu = {k: statistics.median(v) for k, v in cpus.items()}
    # what -j 2 cannot split: start-up, planning, pxr's import (a run on one glb, one usdc)
    few = [next(p for p in paths if p.suffix == s) for s in (".glb", ".usdc")]
    serial = statistics.median(
        run([*ours(few[0], out / "few", "--mode", "root", *EDIT), str(few[1])], out / "few")[1]
        for _ in range(args.repeat)
    )
    worst = cross_check(paths, inputs, out / "j1", out / "bare")
    results["xft -j1 fsync"] = median(
        ours(inputs, out / "fsync", "--mode", "root", *EDIT), args.repeat, out / "fsync"
    )
    results["bake -j2"] = median(
        ours(inputs, out / "bake", "--mode", "bake", *EDIT, "--no-fsync", "-j", "2"),
        1,
        out / "bake",
    )
    for key, seconds in results.items():
        print(f"  {key:<14} {seconds:8.2f} s   {1000 * seconds / n:7.2f} ms/file")
    help_s = median([XFT, "batch", "--help"], 7)
    numpy_s = median([sys.executable, "-c", "import numpy"], 7)
    print(f"  batch --help   {help_s:8.3f} s   import numpy {numpy_s:.3f} s")
    print(f"world matrices, ours vs bare loop: max relative |difference| {worst:.2e}")
    speedup = results["xft -j1"] / results["xft -j2"]
    per_file = results["xft -j1"] / results["bare loop"]
    print(f"-j2 speed-up over -j1        {speedup:5.2f}x   (target >= 1.7)")
    print(f"  two processes on a pure-Python loop now: {statistics.median(ceiling):.2f}x")
    projected = cpu["xft -j1"] / (serial + (cpu["xft -j2"] - serial) / 2)
    print(
        f"  with two free cores, from CPU seconds (-j1 {cpu['xft -j1']:.2f}, -j2 "
        f"{cpu['xft -j2']:.2f}, unsplittable {serial:.2f}): {projected:.2f}x"
    )
    print(f"ours -j1 / bare loop, a file {per_file:5.2f}    (target <= 1.10)")
    print(f"  with fsync                 {results['xft -j1 fsync'] / results['bare loop']:5.2f}")
    print(f"batch --help - import numpy  {help_s - numpy_s:5.3f} s (target <= 0.25 s)")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
