"""How a command line ends: one line for an error, an interrupt or a termination, never a traceback.

:func:`guarded` runs a command: an :class:`~rfp_sim.errors.RfpSimError` prints
``PROG: error: MESSAGE`` and gives exit code 2 (75 for a
:class:`~rfp_sim.errors.ResumableError`); Ctrl-C (SIGINT) or SIGTERM print
``PROG: interrupted`` / ``PROG: terminated`` and give 128 + the signal number (130, 143). Both
signals raise :class:`Interrupted` (a ``KeyboardInterrupt``) in the running code, so every
``finally`` and :func:`rfp_sim.process.files.atomic_path` clean-up runs and no temporary file is
left.

Extension modules may turn the ``KeyboardInterrupt`` into an error of their own (MuJoCo's
import raises ``ImportError``, ctypes ``ArgumentError``, a solver a failed status): once a
signal has arrived, whatever the command raises or returns ends as that signal's line and code
(a command that reports the interrupt itself, such as ``rfp-sim study``, returns 128 + the
signal number and is left to it).

A signal that arrives while the program is still importing (before :func:`guarded` runs, when
nothing has been written yet) prints the same line and exits at once with the same code. The
entry points call :func:`~rfp_sim.process.command_line.start_command_line` before they import
anything heavy; importing the library installs nothing, so a library user's interpreter keeps
Python's own handlers.

Native code that polls for signals itself (IPOPT inside CasADi prints its own warning when a
Python signal handler raises) runs inside :func:`deferred_signals`: a signal is only recorded,
the native loop asks :func:`signal_pending` when to stop, and the handler that was in force runs
once the block ends.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

from rfp_sim.errors import RfpSimError

EXIT_BAD_INPUT = 2
_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_WORDS = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}
_state: dict = {"prog": "rfp-sim", "guarded": 0, "signal": 0, "handled": 0}


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(_word(signum))
        self.signum = signum


def _word(signum: int) -> str:
    return _WORDS.get(signal.Signals(signum), "interrupted")


def _handler(signum: int, frame: FrameType | None) -> None:
    _state["signal"] = _state["signal"] or signum
    if _state["guarded"]:
        raise Interrupted(signum)
    print(f"{_state['prog']}: {_word(signum)}", file=sys.stderr, flush=True)
    os._exit(128 + signum)  # still importing: nothing to clean up, no frame to unwind


def arrived() -> tuple[int, str]:
    """The signal that arrived under :func:`guarded` and its word (``interrupted`` for SIGINT,
    ``terminated`` for SIGTERM); ``(SIGINT, "interrupted")`` if none did (a
    ``KeyboardInterrupt`` raised by Python's own handler, or in a library user's process)."""
    signum = int(_state["signal"]) or int(signal.SIGINT)
    return signum, _word(signum)


def handlers_installed() -> bool:
    """Whether :func:`install` has run in this process."""
    return signal.getsignal(signal.SIGTERM) is _handler


def install(prog: str) -> None:
    """Route SIGINT and SIGTERM through :class:`Interrupted`; messages start with ``prog``."""
    _state["prog"] = prog
    for sig in _SIGNALS:
        signal.signal(sig, _handler)


def set_prog(prog: str) -> None:
    """Name the program in the messages from now on (``rfp-sim plan`` once parsed)."""
    _state["prog"] = prog


def one_line_warnings() -> None:
    """Print every warning as one line ``PROG: warning: MESSAGE`` on stderr."""
    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: object = None, line: str | None = None) -> None:
        print(f"{_state['prog']}: warning: {message}", file=sys.stderr)

    warnings.showwarning = show


def exit_code(error: KeyboardInterrupt) -> int:
    """128 + the signal number (130 for Ctrl-C)."""
    return 128 + int(getattr(error, "signum", signal.SIGINT))


#: Exit code when stdout's reader closed the pipe: 128 + SIGPIPE, what a shell reports.
EXIT_BROKEN_PIPE = 141


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # no file descriptor behind sys.stdout (tests)
        pass


def _unraisable(hook: Callable[[sys.UnraisableHookArgs], object]
                ) -> Callable[[sys.UnraisableHookArgs], object]:
    """A ``sys.unraisablehook`` that drops an :class:`Interrupted` Python could not raise.

    The handler raises at whatever bytecode runs when the signal arrives; inside a
    ``__del__``, a weakref callback or a finaliser Python cannot propagate it and would print
    "Exception ignored in ..." with a traceback. Instead the signal is sent again a moment
    later, so that it raises in the command's own code; anything else goes to ``hook``.
    """
    def drop_interrupt(args: sys.UnraisableHookArgs) -> object:
        if args.exc_type is not None and issubclass(args.exc_type, Interrupted):
            signum = int(getattr(args.exc_value, "signum", signal.SIGINT))
            again = threading.Timer(_RESEND_AFTER_S, _resend, (signum,))
            again.daemon = True
            again.start()
            return None
        return hook(args)

    return drop_interrupt


#: Delay before an interrupt swallowed by a finaliser is sent again [s] (:func:`_unraisable`).
_RESEND_AFTER_S = 0.05


def _resend(signum: int) -> None:
    """Send ``signum`` to this process again, unless the command has ended or winds down."""
    if _state["guarded"] and not _state["handled"]:
        os.kill(os.getpid(), signum)


def guarded(prog: str, command: Callable[[], int]) -> int:
    """Run ``command``; map errors and signals to one line on stderr and an exit code.

    The signal handlers, the warning printer and ``sys.unraisablehook`` in force before are
    restored afterwards.
    """
    before = [(sig, signal.getsignal(sig)) for sig in _SIGNALS]
    show_before, prog_before = warnings.showwarning, _state["prog"]
    unraisable_before = sys.unraisablehook
    install(prog)
    one_line_warnings()
    sys.unraisablehook = _unraisable(unraisable_before)
    _state["guarded"] += 1
    _state["signal"] = _state["handled"] = 0
    code, prog_now = 0, prog
    try:
        code = int(command() or 0)
        sys.stdout.flush()  # here, so a reader that went away is caught below, not at exit
    except KeyboardInterrupt as e:
        _state["signal"] = _state["signal"] or exit_code(e) - 128
    except RfpSimError as e:
        if not _state["signal"]:
            print(f"{_state['prog']}: error: {e}", file=sys.stderr)
            return int(getattr(e, "exit_code", EXIT_BAD_INPUT))
    except BrokenPipeError:  # the reader went away (``| head``): stop quietly, as `cat` does
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except Exception:
        if not _state["signal"]:
            raise  # a bug: its traceback is wanted
    finally:
        _state["guarded"] -= 1
        prog_now, _state["prog"] = _state["prog"], prog_before
        warnings.showwarning = show_before
        sys.unraisablehook = unraisable_before
        for sig, handler in before:
            signal.signal(sig, handler)
    expected = 128 + int(_state["signal"])
    if _state["signal"] and code != expected:  # (a command that reported it returns expected)
        print(f"{prog_now}: {_word(_state['signal'])}", file=sys.stderr)
        return expected
    return code


def raise_if_interrupted() -> None:
    """Raise :class:`Interrupted` if a signal arrived under :func:`guarded` but its exception
    was swallowed. CasADi's SWIG conversions catch whatever a Python function they call
    raises (``DM_from_array`` while adam builds the symbolic dynamics), KeyboardInterrupt
    included, and the command would run on to the end. Called where that would do harm: as a
    :func:`deferred_signals` block (a solve) begins and before
    :func:`rfp_sim.process.files.atomic_path` puts a file in place."""
    if _state["guarded"] and _state["signal"] and not _state["handled"]:
        raise Interrupted(_state["signal"])


def interrupt_handled() -> None:
    """Tell :func:`raise_if_interrupted` that the command caught the interrupt on purpose and
    winds down itself (``rfp-sim study`` writes the finished episodes, then reports)."""
    _state["handled"] = 1


_pending: list[int] = []


def signal_pending() -> bool:
    """Whether a SIGINT or SIGTERM arrived inside the running :func:`deferred_signals` block."""
    return bool(_pending)


@contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while the block runs, then handle the first one that arrived.

    Only signals with a Python handler are held, and only in the main thread (elsewhere the
    block runs unchanged). The held handler (``default_int_handler`` raises
    ``KeyboardInterrupt``; the command line's raises :class:`Interrupted`) runs when the block
    ends, also when it ends in an error.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    raise_if_interrupted()
    held: dict[int, Callable[[int, FrameType | None], object]] = {
        int(sig): h for sig in _SIGNALS if callable(h := signal.getsignal(sig))}

    def record(signum: int, frame: FrameType | None) -> None:
        _pending.append(signum)

    outer = list(_pending)
    _pending.clear()
    for sig in held:
        signal.signal(sig, record)
    try:
        yield
    finally:
        for sig, handler in held.items():
            signal.signal(sig, handler)
        arrived = [s for s in _pending if s in held]
        _pending[:] = outer
        if arrived:
            held[arrived[0]](arrived[0], None)
