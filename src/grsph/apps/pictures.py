"""Rendered pictures and movies of dumps (grsph-plot --render, --movie): the images of
grsph.render drawn with a colour bar in code or cgs units."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.animation
import matplotlib.colors
import matplotlib.pyplot as plt
import numpy as np

from grsph.dump import DumpError, dump_numbers, read_dump
from grsph.render import FIELDS, Picture, render

LINEAR_FIELDS = ("lorentz", "v", "vr")  #: drawn on a linear scale by default


@dataclass
class View:
    """What to render and how: grsph.render.render's arguments and the colour scale."""

    field: str = "rho"
    section: bool = False
    axis: str = "z"
    npix: int = 512
    extent: tuple[float, float, float, float] | None = None
    depth: float = 0.0
    azimuth: float = 0.0
    inclination: float = 0.0
    cgs: bool = False
    log: bool | None = None  #: None: log for densities, pressure, energy and entropy
    limits: tuple[float, float] | None = None

    def picture(self, d, path: str | Path = "") -> Picture:
        """The rendering of dump d; a fault names the file ``path`` it came from."""
        try:
            return render(
                d, self.field, self.section, self.axis, self.npix, self.extent, self.depth,
                self.azimuth, self.inclination, self.cgs,
            )  # fmt: skip
        except (ValueError, DumpError) as exc:
            raise type(exc)(f"{path}: {exc}" if path else str(exc)) from None

    def use_log(self, image: np.ndarray) -> bool:
        if self.log is not None:
            return self.log
        return self.field not in LINEAR_FIELDS and bool(np.nanmin(image) > 0)


def _norm(image: np.ndarray, log: bool, limits: tuple[float, float] | None):
    """The colour normalisation: the given limits, else the image's range (log: its positive
    range, floored at 1e-6 of its maximum)."""
    finite = image[np.isfinite(image)]
    if limits is None:
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        if log:
            positive = finite[finite > 0]
            hi = float(positive.max()) if positive.size else 1.0
            lo = max(float(positive.min()) if positive.size else hi, 1e-6 * hi)
        limits = (lo, hi if hi > lo else lo + abs(lo) + 1.0)
    if log:
        return matplotlib.colors.LogNorm(*limits)
    return matplotlib.colors.Normalize(*limits)


def shown(image: np.ndarray, log: bool) -> np.ma.MaskedArray:
    """The image with its empty pixels (no particle; and <= 0 on a log scale) masked, drawn blank."""
    masked = np.ma.masked_invalid(image)
    return np.ma.masked_less_equal(masked, 0) if log else masked


def draw(ax, pic: Picture, norm) -> matplotlib.image.AxesImage:
    """Draw a picture on ax (pixels with no particle left blank)."""
    im = ax.imshow(
        shown(pic.image, isinstance(norm, matplotlib.colors.LogNorm)),
        origin="lower",
        extent=pic.extent,
        norm=norm,
        cmap="inferno",
        interpolation="none",
    )
    ax.set_xlabel(pic.xlabel)
    ax.set_ylabel(pic.ylabel)
    ax.set_aspect("equal")
    return im


def _colour_label(pic: Picture) -> str:
    return f"{pic.label} [{pic.unit}]" if pic.unit else pic.label


def render_figure(dump_path: str | Path, out: str | Path, view: View) -> Path:
    """A PNG of the dump's rendering with its colour bar."""
    d = read_dump(dump_path)
    pic = view.picture(d, dump_path)
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    im = draw(ax, pic, _norm(pic.image, view.use_log(pic.image), view.limits))
    fig.colorbar(im, ax=ax, label=_colour_label(pic))
    kind = f"section at {view.depth:g}" if view.section else "column"
    ax.set_title(f"{Path(dump_path).name}: t = {pic.time:.4g} ({kind})", fontsize=10)
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def movie_writer(out: Path) -> tuple[matplotlib.animation.AbstractMovieWriter, Path]:
    """ffmpeg's mp4 writer where ffmpeg is installed, else a GIF (pillow); the file name gets
    the matching suffix."""
    if matplotlib.animation.writers.is_available("ffmpeg"):
        return matplotlib.animation.FFMpegWriter(fps=10), out.with_suffix(".mp4")
    return matplotlib.animation.PillowWriter(fps=10), out.with_suffix(".gif")


def render_movie(prefix: str | Path, out: str | Path, view: View) -> Path:
    """A movie of the renderings of every dump PREFIX_NNNNN.h5: one extent (the first dump's
    unless given) and one colour scale (the range over all frames unless given)."""
    dumps = list(dump_numbers(prefix).values())
    if not dumps:
        raise DumpError(f"no dumps {prefix}_NNNNN.h5 found")
    first = read_dump(dumps[0])
    pic0 = view.picture(first, dumps[0])
    if view.extent is None:
        view = View(**{**view.__dict__, "extent": pic0.extent})
    pics = [pic0] + [view.picture(read_dump(p), p) for p in dumps[1:]]
    stack = np.stack([p.image for p in pics])
    log = view.use_log(stack)
    norm = _norm(stack, log, view.limits)
    writer, out = movie_writer(Path(out))
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    im = draw(ax, pics[0], norm)
    fig.colorbar(im, ax=ax, label=_colour_label(pics[0]))
    title = ax.set_title("", fontsize=10)
    fig.tight_layout()
    with writer.saving(fig, str(out), dpi=100):
        for path, pic in zip(dumps, pics, strict=True):
            im.set_data(shown(pic.image, log))
            title.set_text(f"{Path(path).name}: t = {pic.time:.4g}")
            writer.grab_frame()
    plt.close(fig)
    return out


def movie_name(prefix: Path, view: View) -> Path:
    """Default movie file: PREFIX_FIELD (suffix chosen by the writer)."""
    return prefix.with_name(f"{prefix.name}_{view.field}.mp4")


__all__ = ["FIELDS", "View", "render_figure", "render_movie"]
