"""Checks of the files and folders a command will write, made before any work starts, so that a
long run does not end in a traceback because its output cannot be written."""

import pathlib

from gaitlab.errors import GaitlabError

VIDEO_SUFFIXES = (".mp4",)


def image_suffixes() -> tuple[str, ...]:
    """The file name suffixes matplotlib writes figures in (.png, .pdf, .svg, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(f".{s}" for s in sorted(FigureCanvasBase.get_supported_filetypes()))


def file(option: str, path, suffixes=None, inside=None) -> pathlib.Path:
    """path as a file to write for option (e.g. "--out"); GaitlabError naming the option when
    it is a folder, when its folder does not exist (nothing is created) and is not inside the
    folder `inside` (a results folder the command makes), or when its suffix is not one of
    suffixes (case-insensitive; None: any)."""
    path = pathlib.Path(path)
    if path.is_dir():
        raise GaitlabError(
            f"{option}: {path} is a folder; expected a file name"
            + (f" ending in {', '.join(suffixes)}" if suffixes else "")
        )
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise GaitlabError(
            f"{option}: expected a file name ending in {', '.join(suffixes)}, got {str(path)!r}"
        )
    folder = path.parent
    made = inside is not None and pathlib.Path(inside).resolve() in (
        folder.resolve(),
        *folder.resolve().parents,
    )
    if not made and not folder.is_dir():
        what = "is a file" if folder.exists() else "does not exist"
        raise GaitlabError(
            f"{option}: the folder {folder} {what}; expected a file in an "
            "existing folder (create the folder first)"
            + ("" if inside is None else f" or in the results folder {inside}")
        )
    return path


def folder(option: str, path) -> pathlib.Path:
    """path as a folder to write results into for option (made, with its parents, when the
    command writes); GaitlabError naming the option when it or a parent is a file."""
    path = pathlib.Path(path)
    for p in (path, *path.parents):
        if p.exists() and not p.is_dir():
            raise GaitlabError(
                f"{option}: {p} is a file; expected a results folder (a new or existing folder)"
            )
    return path
