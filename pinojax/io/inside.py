"""Writes into a run folder that stay inside it.

A run folder is data, and may come from someone else: any name in it may be a symbolic link.
Nothing pinojax writes follows one out of the folder:

- a file written whole (config.json, results.json, replay.json, a video, a figure) goes to a
  new name beside it, opened with O_EXCL | O_NOFOLLOW, and is renamed over the old name, so a
  link there is replaced, never written through (`write_atomically`, `atomic_output`);
- a file appended to (history.csv) is opened with O_NOFOLLOW: a link there is refused;
- a folder written into must resolve inside the run folder (`check_inside`): a link among
  the folders on the way that leads out of it is refused, one that stays inside is followed;
- a folder pinojax rebuilds (the results' staging folder) that is a link is removed as a link.

Each refusal is an `OutsideFolder`, a one-line OSError naming the link.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
from collections.abc import Iterator
from pathlib import Path


class OutsideFolder(OSError):
    """A write into a run folder would follow a link out of it (one line, naming the link)."""


def _within(root: Path, path: Path) -> bool:
    return path == root or root in path.parents


def check_inside(folder, path) -> Path:
    """`path` (a name below `folder`), once the folder it is in resolves inside `folder`;
    `OutsideFolder` naming the link on the way otherwise. Creates no folder."""
    folder, path = Path(folder), Path(path)
    root = folder.resolve()
    parent = path.parent.resolve()
    if not _within(root, parent):
        link = next((p for p in [path.parent, *path.parent.parents]
                     if p.is_symlink() and _within(root, p.parent.resolve())), path.parent)
        raise OutsideFolder(f"{link} is a link out of the run folder {folder}: a run folder may "
                            "not point outside itself; remove the link")
    return path


def make_folder(folder, path) -> Path:
    """`path` as a folder below `folder` (created with its parents), checked by
    `check_inside`; an existing one, or one on the way, that leads out is refused before
    anything is created."""
    path = Path(path)
    check_inside(folder, path / "_")
    path.mkdir(parents=True, exist_ok=True)
    return check_inside(folder, path / "_").parent


def remove_tree(path) -> None:
    """Remove the folder `path` and what it holds; a link there is removed as a link (its
    target stays), a file as a file."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        path.unlink(missing_ok=True)
    elif path.is_dir():
        shutil.rmtree(path, ignore_errors=True)


def _create_new(path: Path) -> int:
    """A descriptor of the new file `path`, opened for writing; what was at that name (a link,
    an interrupted write's file) goes first."""
    with contextlib.suppress(FileNotFoundError, IsADirectoryError):
        path.unlink()
    remove_tree(path)
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)


def write_atomically(folder, path, data: bytes | str) -> None:
    """`data` at `path` (below the run folder `folder`), synced, then renamed into place: never
    half a file, and a link at `path` is replaced, not written through."""
    path = check_inside(folder, path)
    tmp = path.with_name(path.name + ".tmp")
    fd = _create_new(tmp)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def open_append(folder, path, **options):
    """`path` opened to append text (created if missing), refusing a link there
    (`OutsideFolder`) and a folder on the way that leads out of `folder`."""
    path = check_inside(folder, path)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise OutsideFolder(f"{path} is a link: pinojax appends only to a file of the run "
                                "folder itself; remove the link") from None
        raise
    return os.fdopen(fd, "a", **options)


def refuse_link(folder, path) -> Path:
    """`path` unless it is a link that leads out of `folder` (`OutsideFolder`): for a file a
    run folder's own process reads back and rewrites (history.csv)."""
    path = Path(path)
    if path.is_symlink() and not _within(Path(folder).resolve(), path.resolve()):
        raise OutsideFolder(f"{path} is a link out of the run folder {folder}: a run folder "
                            "may not point outside itself; remove the link")
    return path


@contextlib.contextmanager
def atomic_output(folder, path) -> Iterator[Path]:
    """For a writer that takes a file name (a video, a figure): yields a new name beside
    `path`, with its suffix, for the writer to write; renames it to `path` once the writer is
    done, or removes it if the writer fails, so that `path` is either whole or as it was. An
    OSError of the writer (a full disk) comes out as one line naming `path`."""
    path = Path(path)
    make_folder(folder, path.parent)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    os.close(_create_new(tmp))
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as error:
        tmp.unlink(missing_ok=True)
        if isinstance(error, OutsideFolder):
            raise
        raise OSError(f"cannot write {path}: {error.strerror or error}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


#: MJCF attributes that name files MuJoCo reads: includes, meshes, textures, height fields,
#: skins, and the folders they are looked up in.
_MJCF_FILES = ("file", "meshdir", "texturedir", "assetdir")


def check_mjcf_inside(folder, xml) -> None:
    """`OutsideFolder` (one line) if the MJCF file `xml` (below
    `folder`) names a file or folder outside `folder`: its includes and assets, which MuJoCo
    would read. A robot.xml that pinojax writes names none; one that does is not replayed."""
    import xml.etree.ElementTree as ElementTree

    folder, xml = Path(folder), Path(xml)
    root = folder.resolve()
    try:
        tree = ElementTree.parse(xml)
    except (OSError, ElementTree.ParseError):
        return  # the MJCF loader reports it
    for element in tree.iter():
        for attribute in _MJCF_FILES:
            name = element.get(attribute)
            if name is not None and (Path(name).is_absolute() or ".." in Path(name).parts
                                     or not _within(root, (xml.parent / name).resolve())):
                raise OutsideFolder(f"{xml} names {name!r} (<{element.tag} {attribute}=...>), "
                                    f"outside the run folder {folder}: a run folder's MJCF may "
                                    "read only files inside the folder")
