"""Writing the user's files safely: never over one of the inputs, never half-written.

Two rules hold for every file shipid and fmu_builder write (models, expansions, record CSVs, figures, reports):

- :func:`check_output` (and :func:`check_output_folder` for a folder of outputs) refuses, before
  any work starts, an output that is one of the inputs (also through a symlink, a ``./`` or
  absolute spelling, or a hard link), a folder given as an output file, and an output folder
  that does not exist or cannot be written, as ``gcc`` and ``cp`` refuse "input file is the same
  as output file";
- :func:`atomic_write` writes into a temporary file in the target's folder, flushes it to disk
  and ``os.replace``-s it onto the target, so the target is either the old file or the complete
  new one. A failed write (full disk, no permission, an exception of the caller) removes the
  temporary file, leaves the old file as it was and raises :class:`OutputError` naming the target.

Replacing makes the target a new file: a hard link to the old one keeps the old content.
A process killed by SIGKILL (or a power cut) runs no more code, so it can leave its temporary
file behind: a hidden ``.<name>.<random>.part`` beside the target, never the target itself. A
later write of the same target does not read, reuse or remove such a file (another process may
still be writing it); it is safe to delete by hand.

Every problem is an :class:`OutputError`, an :class:`OSError` with the usual ``errno``,
``strerror`` and ``filename``, whose message is the one line the command line prints
(:func:`describe_os_error` gives that line for any OSError).
"""
from __future__ import annotations

import errno
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["PART_SUFFIX", "OutputError", "atomic_write", "check_output", "check_output_folder",
           "describe_os_error"]

#: Suffix of the temporary files of :func:`atomic_write` (``.<target name>.<random>.part``).
PART_SUFFIX = ".part"


class OutputError(OSError):
    """An output file or folder that cannot, or must not, be written.

    Parameters
    ----------
    filename : str or Path
        The output as the user spelt it.
    reason : str
        What is wrong and what was expected (becomes ``strerror``).
    code : int, optional
        The ``errno`` (``errno.EISDIR``, ``errno.ENOSPC``, ...), None for a refusal of shipid's.
    option : str, optional
        The command-line option or parameter that named the output (``"-o"``, ``"--plot"``),
        shown before the file name.
    """

    def __init__(self, filename, reason: str, code: int | None = None, option: str | None = None):
        super().__init__(code, reason, str(filename))
        self.option = option

    def __str__(self) -> str:
        where = f"{self.option} {self.filename}" if self.option else self.filename
        return f"{where}: {self.strerror}"

    def __reduce__(self):  # keep the message through pickling (joblib workers)
        return (type(self), (self.filename, self.strerror, self.errno, self.option))


def describe_os_error(err: OSError) -> str:
    """The one-line message of an OSError: ``<file>: <reason>`` (its ``str`` when it names no file)."""
    if isinstance(err, OutputError) or err.filename is None or not err.strerror:
        return str(err)
    if err.filename2 is not None:
        return f"{err.filename} -> {err.filename2}: {err.strerror}"
    return f"{err.filename}: {err.strerror}"


def _same_file(a: Path, b: Path) -> bool:
    """True when ``a`` and ``b`` are one file: the same path once symlinks and ``.``/``..`` are
    resolved, or (both existing) the same inode, as hard links are."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): not the same file
        return False


def _refuse_inputs(path: Path, inputs, option, outputs, given: str) -> None:
    """Refuse ``path`` (spelt ``given``) when it is one of ``inputs`` or of the other ``outputs``."""
    for item in inputs:
        if item is not None and _same_file(path, Path(item)):
            spelt = "" if os.fspath(item) == given else f" {os.fspath(item)}"
            raise OutputError(given, f"input file{spelt} is the same as output file; expected an "
                              "output that is not one of the inputs", None, option)
    for other_option, other in (outputs or {}).items():
        if other is not None and _same_file(path, Path(other)):
            raise OutputError(given, f"the same file as {other_option} {os.fspath(other)}; expected "
                              "a different file for each output", None, option)


def _check_folder(folder: Path, path: str, option) -> None:
    """Refuse an output folder that is missing, not a folder, or not writable."""
    shown = f"{folder}{os.sep}"
    if not folder.exists():
        raise OutputError(path, f"output folder {shown} does not exist; expected an existing "
                          "folder (create it first)", errno.ENOENT, option)
    if not folder.is_dir():
        raise OutputError(path, f"output folder {folder} is a file; expected a folder",
                          errno.ENOTDIR, option)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(path, f"output folder {shown} is not writable; expected a folder "
                          "this user may write in", errno.EACCES, option)


def check_output(path, inputs=(), *, option: str | None = "-o", outputs=None) -> Path:
    """Refuse an output file before the work that produces it starts.

    Parameters
    ----------
    path : str or Path
        The file to be written.
    inputs : iterable of str or Path (None entries are skipped)
        Every file the command reads; the output may be none of them.
    option : str, optional
        The option that named ``path``, for the message (``"-o"``, ``"--plot"``).
    outputs : dict, optional
        Other outputs of the same command, ``{option: path}``; the output may be none of them.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputError
        The output is an input or another output ("input file is the same as output file"),
        is a folder, is a read-only file, or its folder does not exist or is not writable (a
        device or FIFO such as ``/dev/null`` needs only to be writable itself).
    """
    given, path = os.fspath(path), Path(path)
    _refuse_inputs(path, inputs, option, outputs, given)
    if path.is_dir():
        raise OutputError(given, "is a folder; expected a file to write", errno.EISDIR, option)
    if path.exists() and not path.is_file():  # /dev/null, a FIFO: written in place, not replaced
        if not os.access(path, os.W_OK):
            raise OutputError(given, "is not writable", errno.EACCES, option)
        return path
    folder = Path(os.path.realpath(path)).parent if path.is_symlink() else path.parent
    _check_folder(folder, given, option)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(given, "is read-only; expected a file this user may overwrite",
                          errno.EACCES, option)
    return path


def check_output_folder(folder, inputs=(), *, option: str | None = "--out", names=()) -> Path:
    """Refuse an output folder (created by the writer if it does not exist) before the work.

    Parameters
    ----------
    folder : str or Path
        The folder the command writes into; it may not exist yet (it and its missing parents are
        then created by the writer), but its nearest existing ancestor must be a writable folder.
    inputs : iterable of str or Path
        Every file the command reads.
    option : str, optional
        The option that named the folder, for the message.
    names : iterable of str
        The names of the files the command will write in ``folder``; none of them may be an input.

    Returns
    -------
    Path
        ``folder``.

    Raises
    ------
    OutputError
        The folder is a file or is not writable (or its existing ancestor is not), or one of
        ``names`` in it is an input.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputError(folder, "is a file; expected a folder to write the outputs in",
                          errno.ENOTDIR, option)
    ancestor = folder
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputError(folder, f"{ancestor} is a file; expected a folder to write the outputs "
                          "in", errno.ENOTDIR, option)
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(folder, f"{ancestor}{os.sep} is not writable; expected a folder this "
                          "user may write in", errno.EACCES, option)
    for name in names:
        target = folder / name
        for item in inputs:
            if item is not None and _same_file(target, Path(item)):
                raise OutputError(folder, f"it would overwrite the input file {item} (as "
                                  f"{target}); expected a folder without the inputs' names in it",
                                  None, option)
    return folder


def _new_file_mode() -> int:
    """The permissions ``open`` gives a new file: ``0o666`` less the process's umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextmanager
def atomic_write(path, mode: str = "w", *, encoding: str | None = "utf-8", newline: str | None = None,
                 option: str | None = None):
    """Open a temporary file that replaces ``path`` when the ``with`` block ends without error.

    Parameters
    ----------
    path : str or Path
        The target. A symlink is followed: the file it points to is replaced and the link kept.
        A target that exists and is not a regular file (``/dev/null``, a FIFO) is written in
        place, since it cannot be replaced.
    mode : {"w", "wb"}
        Text or binary.
    encoding, newline : str, optional
        Of the text mode (default UTF-8); ignored for ``"wb"``.
    option : str, optional
        The option that named the target, for the message of an :class:`OutputError`.

    Yields
    ------
    file object
        The temporary file (``.<name>.<random>.part`` in the target's folder), seekable.

    Raises
    ------
    OutputError
        The temporary file could not be created, written, flushed or moved onto the target (the
        ``errno`` and reason of the OSError, the target as ``filename``); the temporary file is
        removed and the target left as it was. Any other exception of the ``with`` block also
        removes the temporary file and leaves the target; it propagates unchanged.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
    >>> with atomic_write(target) as fh:
    ...     _ = fh.write("complete or not at all\\n")
    >>> target.read_text()
    'complete or not at all\\n'
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode {mode!r}: expected 'w' (text) or 'wb' (binary)")
    text = {} if mode == "wb" else {"encoding": encoding, "newline": newline}
    target = Path(os.path.realpath(path))
    if target.exists() and not target.is_file() and not target.is_dir():
        try:
            with open(target, mode, **text) as fh:
                yield fh
        except OSError as err:
            raise _output_error(path, err, option) from err
        return
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=PART_SUFFIX, dir=target.parent)
    except OSError as err:
        raise _output_error(path, err, option) from err
    try:
        with os.fdopen(fd, mode, **text) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        try:
            keep = stat.S_IMODE(os.stat(target).st_mode)
        except FileNotFoundError:
            keep = _new_file_mode()
        os.chmod(tmp, keep)
        os.replace(tmp, target)
    except BaseException as err:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(err, OSError) and not isinstance(err, OutputError):
            raise _output_error(path, err, option) from err
        raise


def _output_error(path, err: OSError, option) -> OutputError:
    """``err`` as an OutputError naming the target the user gave (not the temporary file)."""
    reason = err.strerror or str(err)
    if err.errno == errno.ENOSPC:
        reason += "; the old file is unchanged"
    elif err.errno == errno.EISDIR:
        reason += "; expected a file to write"
    return OutputError(path, f"cannot write ({reason})", err.errno, option)
