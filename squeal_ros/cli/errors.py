"""Input checks shared by the command-line tools, so that a user sees one line, not a traceback.

Each check raises :class:`~squeal_ros.validation.ParameterError` naming the option, the value
and what is allowed; the tools print it as ``<prog>: error: ...`` and exit with code 2.
"""
from __future__ import annotations

import codecs
from pathlib import Path

from squeal_ros.validation import ParameterError

#: Picture formats the reports are written in (matplotlib's raster and vector backends).
IMAGE_SUFFIXES = ('.png', '.svg', '.pdf', '.jpg', '.jpeg', '.tif', '.tiff', '.webp', '.eps')
#: Bytes read to decide whether a file is text.
_SNIFF_BYTES = 1 << 16


def check_plot_path(option: str, path: Path | str | None) -> Path | None:
    """``path`` if its suffix is a picture format (checked before any computation is spent).

    Raises:
        ParameterError: another suffix (``out.txt``) or none.
    """
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in IMAGE_SUFFIXES:
        raise ParameterError(option, str(p), 'a picture file name ending in ' + ', '.join(IMAGE_SUFFIXES))
    return p


def check_text_file(option: str, path: Path | str) -> None:
    """Refuse an existing file that is not UTF-8 text (a YAML file given as a binary by mistake).

    Names that are not files (presets, missing paths) are left to the loaders, which report them.

    Raises:
        ParameterError: the file has NUL bytes or is not valid UTF-8.
    """
    p = Path(path)
    if not p.is_file():
        return
    with p.open('rb') as fh:
        head = fh.read(_SNIFF_BYTES)
    bad = head.find(b'\x00')
    if bad < 0:
        try:
            # Not final when the block was cut: a character split at its end is not an error.
            codecs.getincrementaldecoder('utf-8')().decode(head, final=len(head) < _SNIFF_BYTES)
        except UnicodeDecodeError as exc:
            bad = exc.start
    if bad >= 0:
        raise ParameterError(option, str(p), 'a UTF-8 text YAML file', f'byte {bad} is not text: a binary file?')


def check_output_file(option: str, path: Path | str | None) -> Path | None:
    """``path`` where a file can be written: its folder exists and it is no folder itself (checked
    before any computation is spent, so that an analysis of minutes is not lost at its end).

    Raises:
        ParameterError: the folder is missing or is a file, or the path is a folder.
    """
    if path is None:
        return None
    p = Path(path)
    folder = p.parent   # Path('x').parent is Path('.')
    if p.is_dir():
        raise ParameterError(option, str(p), 'a file name (this is a folder)')
    if not folder.is_dir():
        raise ParameterError(option, str(p), 'a file in an existing folder',
                             f'{folder} is not a folder' if folder.exists() else f'no folder {folder}')
    return p


def check_output_dir(option: str, path: Path | str | None) -> Path | None:
    """``path`` where a folder of outputs can be made or is: not a file, under a folder (or folders
    to be made) that are no files (checked before any computation is spent).

    Raises:
        ParameterError: the path or one of its parents is a file.
    """
    if path is None:
        return None
    p = Path(path)
    for q in (p, *p.parents):
        if q.exists():
            if not q.is_dir():
                raise ParameterError(option, str(p), 'a folder (existing or to be made)',
                                     f'{q} is a file' if q == p else f'{q} is a file, not a folder')
            break
    return p
