"""The command-line layer shared by ``detect``, ``simulate`` and ``compare``: one error policy.

Every command's ``main(argv)`` runs its body through :func:`run_command`, which
turns whatever happens into one exit code and at most one sentence on stderr:

===== ==================================================================
code  when
===== ==================================================================
0     success
1     a file that cannot be read or written (the sentence names the path
      and the reason), an output directory owned by another running
      command, some of several inputs failed, a target not reached, or
      an unexpected internal error (the sentence says where the full
      traceback was saved; it is never printed bare)
2     a usage error: a bad option value or input (the sentence names the
      value and what was expected)
130   Ctrl-C (SIGINT) or SIGTERM (a scheduler or ``kill`` stopping the
      job), also when it makes library code fail on its way out: the
      sentence says what was kept and how to resume
===== ==================================================================

A closed output pipe (``detect ... | head -1``) ends the command quietly with
exit 1: nobody is left to read a message. A signal that arrives after the exit
code is decided (the command's last file written, the interpreter exiting) is
ignored in a command started from the shell: the code stands.

The pieces a command uses:

- :class:`Parser` -- ``argparse`` whose errors are one sentence and exit 2;
  :func:`add_common_options` gives every command ``--version``, ``--out``,
  ``--quiet`` and ``--no-progress``;
- :class:`UsageError` (exit 2) and :class:`FileProblem` (exit 1) to raise from
  the body; any :class:`OSError` that carries a file name counts as the latter;
- :func:`prepare_output_dir` -- checks (and creates) ``--out`` before the
  expensive work starts;
- :class:`OutputLock` -- one command at a time per output directory (an
  exclusively created lock file; a second writer fails at once, naming the
  first);
- :class:`Command` -- the state the body shares with the policy: the output
  directory (where a traceback is saved) and what to say on Ctrl-C;
- :func:`tally_line` -- the closing line when several inputs were given.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import json
import os
import signal
import socket
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from compare.fileio import atomic_write_text, remove_stale_temporaries
from compare.provenance import package_version

__all__ = [
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "Command",
    "FileProblem",
    "OutputLock",
    "Parser",
    "UsageError",
    "add_common_options",
    "prepare_output_dir",
    "run_command",
    "tally_line",
]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
#: Name of the lock file a running command keeps in its output directory.
LOCK_NAME = ".lock"


class UsageError(Exception):
    """A bad option value or input: exit 2 with this one sentence."""


class FileProblem(Exception):
    """A file or directory that cannot be read or written: exit 1 with this one sentence."""


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are the usage line plus one sentence, exit 2."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        message = message.rstrip()
        if message and message[-1] not in ".?!":
            message += "."
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def add_common_options(parser: argparse.ArgumentParser, *, out_default: str,
                       out_help: str) -> None:
    """Add ``--version``, ``--out``, ``--quiet`` and ``--no-progress`` to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    out_default : str
        Default output directory.
    out_help : str
        What the command writes there (for ``--help``).
    """
    parser.add_argument("--version", action="version",
                        version=f"%(prog)s {package_version()}")
    parser.add_argument("--out", default=out_default, metavar="DIR",
                        help=f"{out_help} (default {out_default})")
    parser.add_argument("--quiet", action="store_true",
                        help="print only warnings, errors and the final result (implies "
                             "--no-progress)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def prepare_output_dir(path: str | os.PathLike, option: str = "--out") -> Path:
    """Make sure ``path`` is a directory this process can write; create it if missing.

    Parameters
    ----------
    path : path-like
        The output directory.
    option : str
        The option that named it, for the message.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileProblem
        When ``path`` or one of its parents is a file, or the directory cannot
        be created or written, naming the path and the reason.
    """
    out = Path(path)
    for parent in (out, *out.parents):
        if parent.exists() and not parent.is_dir():
            what = "is a file" if parent == out else f"lies inside the file {parent}"
            raise FileProblem(f"cannot write to {option} {out}: it {what}; expected a "
                              "directory.")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-"):
            pass
    except OSError as exc:
        raise FileProblem(f"cannot write to {option} {out}: {exc.strerror or exc}.") from None
    return out


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    return True


class OutputLock:
    """Exclusive ownership of an output directory for the life of one command.

    The lock is a file ``.lock`` created with ``O_CREAT | O_EXCL`` in the
    directory, holding the owner's pid, host, command line and start time. A
    second command that wants the same directory fails at once with a
    sentence naming the first; a lock left by a process that no longer runs
    on this host (killed with SIGKILL) is taken over. Once the lock is held,
    the temporary files a killed writer left (``.NAME.XXXXXXXX.tmp``, see
    :func:`compare.fileio.remove_stale_temporaries`) are removed; nothing
    already written is touched.

    Parameters
    ----------
    directory : path-like
        The output directory (must exist).
    prog : str
        The command's name, recorded in the lock.
    """

    def __init__(self, directory: str | os.PathLike, prog: str):
        self.path = Path(directory) / LOCK_NAME
        self.prog = prog
        self._held = False

    def _owner(self) -> dict:
        try:
            return json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}

    def acquire(self) -> OutputLock:
        record = {"pid": os.getpid(), "host": socket.gethostname(), "prog": self.prog,
                  "command": [self.prog, *sys.argv[1:]],
                  "started": time.strftime("%Y-%m-%d %H:%M:%S %Z")}
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = self._owner()
                stale = (owner.get("host") == record["host"]
                         and isinstance(owner.get("pid"), int) and not _pid_alive(owner["pid"]))
                if stale:
                    with contextlib.suppress(FileNotFoundError):
                        self.path.unlink()
                    continue
                who = (f"'{' '.join(owner.get('command', [owner.get('prog', '?')]))}' (pid "
                       f"{owner.get('pid', '?')} on {owner.get('host', '?')}, started "
                       f"{owner.get('started', '?')})") if owner else "another command"
                raise FileProblem(
                    f"{self.path.parent} is in use by {who}; wait for it to finish or choose "
                    f"another --out (remove {self.path} only if that command is no longer "
                    "running).") from None
            except OSError as exc:
                raise FileProblem(f"cannot create the lock file {self.path}: "
                                  f"{exc.strerror or exc}.") from None
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(record, fh)
            self._held = True
            remove_stale_temporaries(self.path.parent)  # now no other writer can own one
            return self
        raise FileProblem(f"could not take the lock {self.path}; try again.")  # pragma: no cover

    def release(self) -> None:
        if self._held:
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()
            self._held = False

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


@dataclass
class Command:
    """What a command's body tells the error policy while it runs.

    Attributes
    ----------
    prog : str
        The command's name (``detect``, ``simulate``, ``compare``).
    out : pathlib.Path or None
        The output directory once known: a traceback is saved there.
    on_interrupt : str
        What Ctrl-C keeps and how to resume, one clause (updated by the body
        as it goes).
    """

    prog: str
    out: Path | None = None
    on_interrupt: str = "nothing was written"


def _save_traceback(cmd: Command, text: str) -> Path | None:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    places = [cmd.out] if cmd.out is not None else []
    places.append(Path(tempfile.gettempdir()))
    for place in places:
        try:
            if place is None or not place.is_dir():
                continue
            return atomic_write_text(place / f"{cmd.prog}-error-{stamp}-{os.getpid()}.txt", text)
        except OSError:
            continue
    return None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def run_command(prog: str, body: Callable[[Command, Sequence[str] | None], int],
                argv: Sequence[str] | None) -> int:
    """Run a command's ``body`` under the error policy of this module; return its exit code.

    Parameters
    ----------
    prog : str
        The command's name, the prefix of every message.
    body : callable
        ``body(cmd, argv) -> int``: the command itself. It may raise
        :class:`UsageError`, :class:`FileProblem` or :class:`OSError`; argparse's
        own exits pass through with their code.
    argv : sequence of str or None
        The arguments (None: ``sys.argv[1:]``, a command started from the shell,
        which then ignores Ctrl-C and SIGTERM once its exit code is decided).

    Returns
    -------
    int
        0, 1, 2 or 130 (see the module docstring).
    """
    cmd = Command(prog)
    previous = _terminate_as_interrupt()
    try:
        return int(body(cmd, argv))
    except SystemExit as exc:  # argparse: --help, --version, usage errors
        code = exc.code
        if code is None:
            return EXIT_OK
        if isinstance(code, int):
            return code if code in (EXIT_OK, EXIT_FAILED, EXIT_USAGE) else EXIT_FAILED
        print(f"{prog}: error: {code}", file=sys.stderr)
        return EXIT_FAILED
    except UsageError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except FileProblem as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        return _interrupted(cmd)
    except BrokenPipeError:
        # the reader of stdout went away: say nothing more, leave quietly
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_FAILED
    except OSError as exc:
        reason = exc.strerror or _one_line(exc)
        if exc.filename is not None:
            print(f"{prog}: error: cannot read or write {exc.filename}: {reason}.",
                  file=sys.stderr)
            return EXIT_FAILED
        if exc.errno in _STORAGE_ERRNOS:  # a full or read-only disk, a lost mount: no bug
            where = f" in {cmd.out}" if cmd.out is not None else ""
            print(f"{prog}: error: cannot write{where}: {reason}; {cmd.on_interrupt}.",
                  file=sys.stderr)
            return EXIT_FAILED
        return _interrupted(cmd) if _raised_by_interrupt(exc) else _internal(cmd, exc)
    except Exception as exc:  # the policy: never a bare traceback
        return _interrupted(cmd) if _raised_by_interrupt(exc) else _internal(cmd, exc)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        if argv is None:
            _ignore_late_signals()


def _interrupted(cmd: Command) -> int:
    print(f"\n{cmd.prog}: interrupted; {cmd.on_interrupt}.", file=sys.stderr)
    return EXIT_INTERRUPTED


def _raised_by_interrupt(exc: BaseException) -> bool:
    """True when ``exc`` was raised while a Ctrl-C or SIGTERM was being handled.

    An interrupt can land inside library code that then fails on its way out:
    ``threading.Condition.wait`` interrupted while it re-takes its lock raises
    "release unlocked lock" from the KeyboardInterrupt (seen in a Dask
    ensemble's ``gather``). That is still the interrupt, not an internal error.
    """
    seen = set()
    e = exc.__context__ or exc.__cause__
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__context__ or e.__cause__
    return False


def _ignore_late_signals() -> None:
    """In a command started from the shell (``argv`` None), once its exit code is decided:
    a Ctrl-C or SIGTERM during the interpreter's exit has nothing left to stop, and would
    only turn a finished command into a traceback or a death by signal."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


#: errno values of an OSError that names no file but is the storage's, not a bug:
#: a full disk or quota, a read-only or vanished file system, an I/O error.
_STORAGE_ERRNOS = frozenset(
    getattr(errno, name) for name in ("ENOSPC", "EDQUOT", "EROFS", "EIO", "ESTALE", "EFBIG")
    if hasattr(errno, name)
)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _terminate_as_interrupt():
    """Make SIGTERM stop the command like Ctrl-C (checkpoints kept); return the old handler."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


def _internal(cmd: Command, exc: BaseException) -> int:
    saved = _save_traceback(cmd, "".join(traceback.format_exception(exc)))
    where = f"the full traceback is in {saved}" if saved else "no traceback could be saved"
    print(f"{cmd.prog}: internal error ({_one_line(exc)[:300]}); {where}; please report it.",
          file=sys.stderr)
    return EXIT_FAILED


def tally_line(prog: str, done: int, failed: int, what: str) -> str:
    """The closing line of a command given several inputs, e.g. ``detect: 3 of 4 scans done``.

    Parameters
    ----------
    prog : str
        The command's name.
    done, failed : int
        Inputs processed and inputs that failed.
    what : str
        Plural noun of the inputs (``"scans"``).
    """
    total = done + failed
    text = f"{prog}: {done} of {total} {what} done"
    return text + (f", {failed} failed (see the errors above)" if failed else "")
