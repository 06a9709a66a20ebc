"""Options shared by the commands, each defined once here.

``format_option``, ``precision_option`` and ``debug_option`` are plain click decorators.
Scene commands share ``scene_argument``, ``time_option``, ``euler_order_option`` and
``usd_layout_option``, and load their scene with ``load_scene`` (missing meshes become
warnings there, once).
``rotation_options(...)`` adds the rotation-convention flags and hands the command one
``conv: Conventions`` argument built from them, applying the documented defaults in one place
(sequence ``xyz`` extrinsic, active, degrees, quaternions w x y z, canonical output).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

import click

from .errors import set_debug

F = TypeVar("F", bound=Callable[..., Any])

#: Output formats of every command that prints data (text first: the default).
FORMATS = ("text", "json", "csv")

__all__ = [
    "FORMATS",
    "Command",
    "ROTATION_FLAGS",
    "debug_option",
    "euler_order_option",
    "format_option",
    "load_scene",
    "precision_option",
    "robot_options",
    "variant_option",
    "rotation_options",
    "scene_argument",
    "scene_command",
    "time_option",
    "usd_layout_option",
]


def _format_help(choices: tuple[str, ...], rounded: bool) -> str:
    parts = {
        "text": "text for people" + (" (rounded, see --precision)" if rounded else ""),
        "json": "json (one document, or JSON Lines for streamed rows)",
        "csv": "csv (with a header)",
    }
    listed = [parts[c] for c in choices]
    exact = [c for c in choices if c != "text"]
    tail = f"; {' and '.join(exact)} at full precision" if exact else ""
    return "; ".join(listed) + tail + "."


def format_option(
    f: F | None = None, *, choices: tuple[str, ...] = FORMATS, rounded: bool = True
) -> Any:
    """``--format`` (text by default), passed as ``fmt``; ``choices`` lists exactly what
    the command writes (``@format_option(choices=("text", "json"))``), and the help
    text names only those; ``rounded=False`` for commands whose text has no --precision."""

    def decorate(g: F) -> F:
        return click.option(
            "--format",
            "fmt",
            type=click.Choice(choices),
            default="text",
            show_default=True,
            help=_format_help(choices, rounded),
        )(g)

    return decorate(f) if f is not None else decorate


def precision_option(f: F) -> F:
    """``--precision N``: decimals in text output (default 6)."""
    return click.option(
        "--precision",
        type=click.IntRange(0, 17),
        default=6,
        show_default=True,
        metavar="N",
        help="Decimals in text output: text rounds to 6 decimals unless N is given "
        "(trailing zeros trimmed); json and csv are never rounded.",
    )(f)


class Command(click.Command):
    """A command that refuses an option given twice (usage error, exit 2) instead of
    silently keeping the last value; options declared ``multiple=True`` append."""

    def make_parser(self, ctx: click.Context) -> Any:
        parser = super().make_parser(ctx)
        parse = parser.parse_args

        def parse_args(args: list[str]) -> Any:
            opts, largs, order = parse(args)
            refuse_repeated(ctx, order)
            return opts, largs, order

        parser.parse_args = parse_args
        return parser


def refuse_repeated(ctx: click.Context, order: list[click.Parameter]) -> None:
    """Usage error for the first single-valued option that occurs twice in ``order``
    (click's parse order: one entry per occurrence)."""
    seen: set[str | None] = set()
    for p in order:
        if not isinstance(p, click.Option) or p.multiple or p.count or p.is_eager:
            continue
        if p.name in seen:
            names = "/".join(p.opts + p.secondary_opts)
            raise click.UsageError(
                f"{names} is given more than once: give it once "
                "(a repeated option would silently override the first)",
                ctx=ctx,
            )
        seen.add(p.name)


def debug_option(f: F) -> F:
    """``--debug``: show a Python traceback for errors."""
    return click.option(
        "--debug",
        is_flag=True,
        expose_value=False,
        is_eager=True,
        callback=set_debug,
        help="Show a Python traceback on errors.",
    )(f)


def _check_seq(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    if value is None:
        return None
    from xformtree.errors import XformtreeError
    from xformtree.rotation.euler import parse_seq

    try:
        parse_seq(value)
    except XformtreeError as e:
        raise click.BadParameter(e.message, ctx=ctx, param=param) from None
    return value


# name -> the click.option it adds (kwarg names match the option names).
ROTATION_FLAGS: dict[str, Callable[[F], F]] = {
    "order": click.option(
        "--order",
        default="xyz",
        show_default=True,
        metavar="SEQ",
        callback=_check_seq,
        help="Euler sequence of Euler input (and output unless --to-order): xyz … zyz; "
        "lowercase extrinsic (fixed axes), uppercase intrinsic (moving axes), or "
        "sxyz/rzyx. Angles are given in sequence order.",
    ),
    "to_order": click.option(
        "--to-order",
        default=None,
        metavar="SEQ",
        callback=_check_seq,
        help="Euler sequence of Euler output (default: --order).",
    ),
    "extrinsic": click.option(
        "--extrinsic/--intrinsic",
        "extrinsic",
        default=None,
        help="Override the case of --order/--to-order: fixed axes or moving axes.",
    ),
    "passive": click.option(
        "--passive",
        is_flag=True,
        help="Matrices are passive (a change of basis: the transpose of the active one).",
    ),
    "radians": click.option(
        "--radians", is_flag=True, help="Angles in radians (default: degrees)."
    ),
    "xyzw": click.option(
        "--xyzw",
        is_flag=True,
        help="Quaternions scalar-last x y z w (scipy, ROS, glTF); default w x y z.",
    ),
    "no_canonical": click.option(
        "--no-canonical",
        is_flag=True,
        help="Do not flip output quaternions to w >= 0.",
    ),
    "strict": click.option(
        "--strict",
        is_flag=True,
        help="Errors instead of warnings: gimbal lock in an Euler output, a quaternion "
        "input not of unit length.",
    ),
    "orthonormalize": click.option(
        "--orthonormalize",
        is_flag=True,
        help="Replace a non-orthonormal input matrix by the nearest rotation (SVD), "
        "with a warning, instead of failing. A matrix given with n decimals is "
        "orthonormal within max(1e-6, 3·10^-n).",
    ),
}


def rotation_options(*names: str) -> Callable[[F], F]:
    """Add the named rotation flags (all when none are named); pass ``conv=Conventions``.

    The flags are consumed by the wrapper: the command receives ``conv`` instead.
    """
    chosen = names or tuple(ROTATION_FLAGS)
    unknown = set(chosen) - set(ROTATION_FLAGS)
    if unknown:
        raise ValueError(f"unknown rotation flags: {sorted(unknown)}")

    def decorate(f: F) -> F:
        @functools.wraps(f)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            flags = {name: kwargs.pop(name) for name in chosen}
            kwargs["conv"] = conventions(**flags)
            return f(*args, **kwargs)

        for name in reversed(ROTATION_FLAGS):
            if name in chosen:
                wrapper = ROTATION_FLAGS[name](wrapper)
        return wrapper  # type: ignore[return-value]

    return decorate


def conventions(
    *,
    order: str = "xyz",
    to_order: str | None = None,
    extrinsic: bool | None = None,
    passive: bool = False,
    radians: bool = False,
    xyzw: bool = False,
    no_canonical: bool = False,
    strict: bool = False,
    orthonormalize: bool = False,
) -> Any:
    """The library's ``Conventions`` from the command-line flags (degrees unless radians)."""
    from xformtree.rotation.registry import Conventions

    return Conventions(
        seq=order,
        to_seq=to_order,
        extrinsic=extrinsic,
        passive=passive,
        degrees=not radians,
        xyzw=xyzw,
        canonical=not no_canonical,
        strict=strict,
        orthonormalize=orthonormalize,
    )


# --- scene commands ----------------------------------------------------------------------


def scene_argument(f: F) -> F:
    """``SCENE``: the scene file (a missing file is a data error, exit 1), with the
    reader options of robot and glTF scenes (:func:`robot_options`) and USD variants."""
    return robot_options(variant_option(click.argument("scene", metavar="SCENE")(f)))


def scene_command(
    name: str,
    *,
    formats: tuple[str, ...] = FORMATS,
    order: bool = False,
    usd_layout: bool = False,
    precision: bool = True,
    rounded: bool = True,
) -> Callable[[F], click.Command]:
    """The decorator of a command that reads one scene: ``SCENE`` (:func:`scene_argument`)
    first, then the command's own arguments and options (the decorators below this one),
    then as asked --order, --usd-layout, and always --time, --format (``formats``,
    ``rounded``: see :func:`format_option`), --precision unless ``precision=False``, and
    --debug, in that order in the help."""

    def decorate(f: F) -> click.Command:
        own = list(getattr(f, "__click_params__", []))
        f.__click_params__ = []  # type: ignore[attr-defined]
        f = debug_option(f)
        if precision:
            f = precision_option(f)
        f = format_option(f, choices=formats, rounded=rounded)
        f = time_option(f)
        if usd_layout:
            f = usd_layout_option(f)
        if order:
            f = euler_order_option(f)
        f.__click_params__ += own  # type: ignore[attr-defined]
        return click.command(name, cls=Command)(scene_argument(f))

    return decorate


def _check_variants(
    ctx: click.Context, param: click.Parameter, value: tuple[str, ...]
) -> tuple[str, ...]:
    from xformtree.errors import XformtreeError
    from xformtree.io.usd.variants import parse_variant

    for text in value:
        try:
            parse_variant(text)
        except XformtreeError as e:
            raise click.BadParameter(e.message, ctx=ctx, param=param) from None
    return value


def variant_option(f: F) -> F:
    """``--variant SET=NAME`` (repeatable; ``/prim/path:SET=NAME`` for one prim): USD
    variant selections, given to every scene the command reads (the ``variants`` reader
    option, through :func:`xformtree.io.registry.reader_options`; a format without
    variants refuses it)."""

    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from xformtree.io.registry import reader_options

        variants = list(kwargs.pop("variants"))
        with reader_options({"variants": variants or None}):
            return f(*args, **kwargs)

    return click.option(  # type: ignore[return-value]
        "--variant",
        "variants",
        multiple=True,
        metavar="SET=NAME",
        callback=_check_variants,
        help="USD: select variant NAME of set SET on the root prims that have it, or on one "
        "prim with /prim/path:SET=NAME, before reading (repeatable).",
    )(wrapper)


def _joint_values(ctx: click.Context, param: click.Parameter, value: tuple[str, ...]) -> Any:
    """``--joint NAME=VALUE`` (repeatable, or comma-separated) -> {name: value}."""
    out: dict[str, float] = {}
    for item in value:
        for part in item.split(","):
            name, eq, text = part.partition("=")
            if not part.strip():
                continue
            try:
                number = float(text)
            except ValueError:
                number = float("nan")
            if not eq or not name.strip() or number != number:
                raise click.BadParameter(f"{part!r}: expected NAME=NUMBER", ctx=ctx, param=param)
            out[name.strip()] = number
    return out


def robot_options(f: F) -> F:
    """``--joint NAME=VALUE``, ``--joints FILE``, ``--package-dir DIR``, ``--radians`` and
    ``--strict``: joint values and mesh folders of URDF robots; ``--scene`` and
    ``--animation``: which scene and animation of a glTF file. The wrapper consumes
    them and runs the command inside :func:`xformtree.io.registry.reader_options`, so
    every scene it reads gets them (a format that takes no joint values refuses them);
    ``click.get_current_context().meta["xformtree.robot"]`` holds them as a dict too."""

    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from xformtree.io.registry import reader_options

        joints: dict[str, float] = {}
        joints_file = kwargs.pop("joints_file")
        if joints_file is not None:
            from xformtree.io.urdf.read import read_joint_file

            joints.update(read_joint_file(joints_file))
        joints.update(kwargs.pop("joint"))
        dirs = kwargs.pop("package_dirs")
        radians, strict = kwargs.pop("radians"), kwargs.pop("strict")
        robot = {"joints": joints, "package_dirs": dirs, "radians": radians, "strict": strict}
        click.get_current_context().meta["xformtree.robot"] = robot
        given = {
            "joints": joints or None,
            "package_dirs": list(dirs) or None,
            "scene": kwargs.pop("scene_choice"),
            "animation": kwargs.pop("animation"),
        }
        fallback = {"degrees": not radians, "strict": strict}
        with reader_options(given, fallback):
            return f(*args, **kwargs)

    for opt in (
        click.option(
            "--animation",
            metavar="N|NAME",
            default=None,
            help="glTF: the animation --time samples (index or name; default 0).",
        ),
        click.option(
            "--scene",
            "scene_choice",
            metavar="N|NAME",
            default=None,
            help="glTF: the scene whose nodes are the frames (index or name; default: the "
            "file's `scene`, else 0).",
        ),
        click.option(
            "--strict",
            is_flag=True,
            help="Robots: a joint value outside its limits is an error (default: a warning).",
        ),
        click.option(
            "--radians",
            is_flag=True,
            help="Robots: revolute and continuous joint values in radians (default: degrees).",
        ),
        click.option(
            "--package-dir",
            "package_dirs",
            multiple=True,
            metavar="DIR",
            help="Robots: a folder package:// mesh names are looked up in (repeatable).",
        ),
        click.option(
            "--joints",
            "joints_file",
            default=None,
            metavar="FILE",
            help="Robots: joint values from a YAML or JSON mapping name -> value.",
        ),
        click.option(
            "--joint",
            multiple=True,
            metavar="NAME=VALUE",
            callback=_joint_values,
            help="Robots: one joint's value (repeatable, or comma-separated); degrees for "
            "revolute and continuous joints, meters for prismatic ones; unset joints are 0.",
        ),
    ):
        wrapper = opt(wrapper)
    return wrapper  # type: ignore[return-value]


def _check_time(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
    if value is None:
        return None
    import math

    if not math.isfinite(value):
        from xformtree.errors import XformtreeError

        raise XformtreeError(f"--time must be a finite number, got {value!r}")
    return value


def time_option(f: F) -> F:
    """``--time T``: when keyframes are sampled (passed as ``time``, None by default)."""
    return click.option(
        "--time",
        type=float,
        default=None,
        metavar="T",
        callback=_check_time,
        help="Sample keyframes at time T (clamped to the keys); on a USD stage T is a "
        "time code. Default: YAML keyed frames at their first key, USD's default time "
        "code (time samples not used).",
    )(f)


def euler_order_option(f: F) -> F:
    """``--order SEQ`` for Euler angles in decompositions (passed as ``order``)."""
    return click.option(
        "--order",
        default="xyz",
        show_default=True,
        metavar="SEQ",
        callback=_check_seq,
        help="Euler sequence of the decomposition's angles: xyz … zyz, lowercase extrinsic "
        "(fixed axes), uppercase intrinsic (moving axes), or sxyz/rzyx; degrees, in "
        "sequence order.",
    )(f)


def usd_layout_option(f: F) -> F:
    """``--usd-layout``: print matrices transposed, as USD's GfMatrix4d (row vectors)."""
    return click.option(
        "--usd-layout",
        is_flag=True,
        help="Print matrices in USD's layout: transposed, row vectors (p' = p·M), "
        "translation in the last row.",
    )(f)


def load_scene(path: str) -> Any:
    """``xformtree.load(path)``, with what ``check`` calls errors but the load composed
    around (missing mesh files; USD's missing sublayers, references, op attributes…)
    reported as warnings: commands that need no geometry carry on with USD's result."""
    from xformtree import load
    from xformtree.scene.check import SHOWN_CODES

    from .errors import warn

    scene = load(path)
    for finding in scene.findings:
        if finding.code in SHOWN_CODES:
            where = finding.location()
            if finding.frame and finding.file and finding.line is None:
                where += f": {finding.frame}"  # a stage file and a prim path
            warn(f"{where}: {finding.message}" if where else finding.message)
    return scene
