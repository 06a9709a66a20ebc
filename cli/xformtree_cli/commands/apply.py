"""``xft apply SCENE -o OUT``: bake world transforms into every mesh of a scene and write them.

Calls :func:`xformtree.jobs.apply.apply_scene`; prints its warnings and a one-line summary on
stderr (the data is the written files, so stdout stays empty).
"""

from __future__ import annotations

import click

from ..errors import warn
from ..options import Command, debug_option, scene_argument, time_option

__all__ = ["apply"]

_WRITABLE = ("glb", "gltf", "obj", "ply", "stl", "off", "usda", "usdc", "usd")

HELP = """Bake each frame's world matrix into its meshes and write them to OUT.

\b
Every mesh is baked with its frame's world matrix W at --time (column
vectors: v' = W·v), or with W_F⁻¹·W to express it in frame F (--frame F);
normals by the inverse transpose, winding reversed under a mirror so
outward normals stay outward. Apply needs geometry: a missing mesh file
is an error.

\b
Layouts:
  -o DIR            one file per mesh: DIR/<frame path>.<ext>
                    (/base/shoulder -> DIR/base/shoulder.glb); the format
                    is --to, else each mesh's own.
  --merge           one file with every mesh: OUT if it has a mesh
                    extension, else OUT/<scene name>.<--to>.
  --keep-hierarchy  one USD file: the frames as prims with their local
                    matrices as xformOps, the meshes unbaked below them.

Formats (--to or OUT's extension): glb gltf obj ply stl off usda usdc usd.
Outputs are written atomically (temporary file beside each, then rename);
inputs are never written; an existing output is refused unless --overwrite
(or kept with --skip-existing), before anything is written.

\b
Example:
  xft apply samples/robot_arm.yaml -o out/ --merge --to glb
"""


@click.command(
    "apply", cls=Command, help=HELP, short_help="Bake world transforms into the scene's meshes."
)
@scene_argument
@click.option(
    "-o",
    "--output",
    "out",
    required=True,
    metavar="OUT",
    help="Output folder, or file with --merge/--keep-hierarchy.",
)
@time_option
@click.option(
    "--frame",
    "frame",
    metavar="F",
    help="Express the meshes in frame F (W_F⁻¹·W) instead of world.",
)
@click.option("--merge", is_flag=True, help="Write one file holding every mesh.")
@click.option("--to", "to", type=click.Choice(_WRITABLE), help="Output format.")
@click.option(
    "--keep-hierarchy",
    is_flag=True,
    help="USD output: frames as prims with xformOps, meshes not baked.",
)
@click.option("--overwrite", is_flag=True, help="Replace outputs that exist.")
@click.option("--skip-existing", is_flag=True, help="Keep outputs that exist; write the rest.")
@click.option(
    "--no-fsync",
    is_flag=True,
    help="Do not flush outputs to the disk before their rename: faster; still "
    "atomic if the run is killed, not if the machine loses power.",
)
@debug_option
def apply(
    scene: str,
    out: str,
    time: float | None,
    frame: str | None,
    merge: bool,
    to: str | None,
    keep_hierarchy: bool,
    overwrite: bool,
    skip_existing: bool,
    no_fsync: bool,
) -> int:
    from xformtree.errors import XformtreeError
    from xformtree.jobs.apply import apply_scene, check_output_args

    ctx = click.get_current_context()
    if overwrite and skip_existing:
        raise click.UsageError("--overwrite and --skip-existing exclude each other", ctx=ctx)
    try:
        check_output_args(out, merge=merge, to=to, keep_hierarchy=keep_hierarchy)
    except XformtreeError as e:
        raise click.UsageError(e.message, ctx=ctx) from None
    report = apply_scene(
        scene,
        out,
        time=time,
        frame=frame,
        merge=merge,
        to=to,
        keep_hierarchy=keep_hierarchy,
        overwrite=overwrite,
        skip_existing=skip_existing,
        fsync=not no_fsync,
    )
    for w in report.warnings:
        warn(w)
    written, skipped = report.written, report.skipped
    meshes = sum(o.meshes for o in written)
    vertices = sum(o.vertices for o in written)
    where = written[0].path if len(written) == 1 else f"{len(written)} files in {out}"
    parts = [
        f"xformtree: wrote {where} ({meshes} mesh{'es' if meshes != 1 else ''}, "
        f"{vertices} vertices)"
    ]
    if skipped:
        parts.append(f"kept {len(skipped)} existing (--skip-existing)")
    click.echo("; ".join(parts), err=True)
    return 0
