"""``xft convert SCENE OUT``: YAML -> USD (.usda/.usdc/.usd) and USD -> YAML (ops form).

Calls :func:`xformtree.jobs.convert.convert`; prints its warnings and a one-line summary on
stderr (the data is the written file, so stdout stays empty).
"""

from __future__ import annotations

import click

from ..errors import warn
from ..options import Command, debug_option, scene_argument, time_option

__all__ = ["convert"]

_MESH_FORMATS = ("usdc", "usda", "usd", "obj", "ply", "glb", "gltf", "stl", "off")

HELP = """Convert SCENE to OUT: YAML -> USD, USD -> YAML; the format is OUT's extension
(.usda text, .usdc or .usd binary, .yaml/.yml).

\b
YAML -> USD: one Xform prim per frame whose xformOps reproduce its ops one
to one, in double precision (TRS frames in XformCommonAPI order with
translate:pivot and !invert!translate:pivot; keyframes as time samples,
the first key also the default value; prototypes as instanceable
references to prims under an abstract "prototypes" class; meshes as
UsdGeom.Mesh), upAxis and metersPerUnit set.
USD -> YAML: the ops form, one op per xformOp (!invert! as invert: true,
transform ops as matrix rows), animated prims as keyframes when their ops
are translate, pivot, orient or one rotateX/Y/Z, scale (else use --time),
instances as prototypes, Scopes as identity frames, each Mesh prim
exported to OUT-stem_meshes/<prim path>.<--mesh-format>.

World matrices are kept (a YAML -> USD -> YAML -> USD round trip agrees to
1e-12). --time T writes the scene as it is at T, without animation.
OUT is written atomically; it is never SCENE, and an existing OUT is
refused unless --overwrite (or kept with --skip-existing). Every mesh file
must exist.

\b
Example:
  xft convert samples/robot_arm.yaml robot_arm.usda
"""


@click.command(
    "convert", cls=Command, help=HELP, short_help="Convert a scene: YAML -> USD, USD -> YAML."
)
@scene_argument
@click.argument("out", metavar="OUT")
@time_option
@click.option("--overwrite", is_flag=True, help="Replace OUT if it exists.")
@click.option("--skip-existing", is_flag=True, help="Keep OUT if it exists (write nothing).")
@click.option("--mesh-format", type=click.Choice(_MESH_FORMATS), default="usdc", show_default=True,
              help="USD -> YAML: the files Mesh prims are exported to (usdc keeps polygons, "
              "normals, UVs and face sets).")  # fmt: skip
@click.option("--no-fsync", is_flag=True,
              help="Do not flush OUT to the disk before its rename: faster; still atomic if "
              "the run is killed, not if the machine loses power.")  # fmt: skip
@debug_option
def convert(
    scene: str,
    out: str,
    time: float | None,
    overwrite: bool,
    skip_existing: bool,
    mesh_format: str,
    no_fsync: bool,
) -> int:
    from xformtree.errors import XformtreeError
    from xformtree.jobs.convert import OUTPUT_EXTENSIONS, output_kind
    from xformtree.jobs.convert import convert as run

    ctx = click.get_current_context()
    if overwrite and skip_existing:
        raise click.UsageError("--overwrite and --skip-existing exclude each other", ctx=ctx)
    try:
        output_kind(out)
    except XformtreeError as e:
        raise click.BadParameter(
            f"{e.message}", ctx=ctx, param_hint=f"OUT ({', '.join(OUTPUT_EXTENSIONS)})"
        ) from None
    result = run(
        scene,
        out,
        time=time,
        overwrite=overwrite,
        skip_existing=skip_existing,
        fsync=not no_fsync,
        mesh_format=mesh_format,
    )
    for w in result.warnings:
        warn(w)
    if result.status == "skipped":
        click.echo(f"xformtree: {out} exists: kept (--skip-existing)", err=True)
        return 0
    counts = [
        (result.frames, "frame", "frames"),
        (result.prims if result.kind == "usd" else 0, "prim", "prims"),
        (result.meshes, "mesh", "meshes"),
        (result.instances, "instance", "instances"),
        (result.prototypes, "prototype", "prototypes"),
        (result.animated_frames, "animated frame", "animated frames"),
    ]
    parts = [f"{n} {one if n == 1 else many}" for n, one, many in counts if n or one == "frame"]
    click.echo(f"xformtree: wrote {out} ({', '.join(parts)})", err=True)
    return 0
