"""Ctrl-C and SIGTERM are never lost, even when they arrive inside a C callback.

A SIGTERM that arrived while numba's LLVM object cache was writing its files ran the handler
inside that ctypes callback: the ``Terminated`` it raised was printed as "Exception ignored" and
swallowed, and ``pushmpc run`` finished its 30,000 steps and exited 0 with its output. Here a
libc ``qsort`` comparator plays numba's callback: the signal is delivered inside it, ctypes
swallows the exception, and the closed loop, the output folder and the sweep must raise it again.
"""

from __future__ import annotations

import ctypes
import os
import signal
import threading
from pathlib import Path

import pytest

from pushmpc.interrupts import Terminated, raise_pending, signals_raise
from pushmpc.outfolder import OutputFolder

_CMP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)


def signal_inside_c_callback(sig: int) -> None:
    """Send ``sig`` to this process from a callback libc calls; ctypes swallows what it raises."""
    calls = []

    def compare(a: int, b: int) -> int:
        calls.append(1)
        os.kill(os.getpid(), sig)  # the handler runs here, inside the callback
        calls.append(2)  # not reached: the handler raised
        return 0

    keep = _CMP(compare)
    arr = (ctypes.c_int * 2)(2, 1)
    ctypes.CDLL(None).qsort(arr, 2, ctypes.sizeof(ctypes.c_int), keep)
    assert calls == [1], "the handler did not raise inside the callback"


@pytest.fixture(autouse=True)
def _main_thread() -> None:
    if threading.current_thread() is not threading.main_thread():  # pragma: no cover
        pytest.skip("signal handlers need the main thread")


@pytest.mark.parametrize(("sig", "exc"), [(signal.SIGTERM, Terminated),
                                          (signal.SIGINT, KeyboardInterrupt)])
def test_a_swallowed_signal_is_raised_again_once(sig: int, exc: type, capsys) -> None:
    with signals_raise():
        signal_inside_c_callback(sig)  # returns: swallowed
        with pytest.raises(exc) as info:
            raise_pending()
        assert type(info.value) is exc  # SIGINT is not reported as SIGTERM, nor the reverse
        raise_pending()  # once only
    assert "Exception ignored" not in capsys.readouterr().err  # raised again, so not printed


def test_an_interrupt_caught_on_purpose_is_not_raised_again() -> None:
    """The ROS node catches Ctrl-C and then commits its outputs: that must not raise."""
    with signals_raise():
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt:
            pass
        raise_pending()


def test_other_unraisable_errors_still_reach_the_previous_hook(monkeypatch) -> None:
    class Noisy:
        def __del__(self) -> None:
            raise ValueError("from __del__")

    seen: list[BaseException] = []
    monkeypatch.setattr("sys.unraisablehook", lambda info: seen.append(info.exc_value))
    with signals_raise():
        Noisy()
        raise_pending()  # a ValueError is not an interrupt
    assert [str(e) for e in seen] == ["from __del__"]


def test_handlers_restored_and_nothing_pending_afterwards() -> None:
    before = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    with signals_raise():
        signal_inside_c_callback(signal.SIGTERM)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    raise_pending()  # the swallowed one belonged to the block that ended


def test_second_sigterm_while_cleaning_up_is_ignored() -> None:
    with signals_raise():
        with pytest.raises(Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
        raise_pending()  # it propagated: not raised a second time
        os.kill(os.getpid(), signal.SIGTERM)  # ignored: no exception


def _line_scenario(steps: int):
    from pushmpc.scenario import scenario_from_dict

    return scenario_from_dict({"name": "int", "plant": "quasistatic",
                               "duration": steps * 0.1,
                               "task": {"segments": [{"kind": "line", "length": 2.0}]}})


def test_closed_loop_stops_at_the_next_step(monkeypatch) -> None:
    """The loop raised nothing and ran to its end (the CI failure)."""
    from pushmpc import simulation

    sc = _line_scenario(40)
    policy = simulation.make_policy(sc)
    real, calls = policy.step, []

    def step(m):
        calls.append(1)
        if len(calls) == 5:
            signal_inside_c_callback(signal.SIGTERM)
        return real(m)

    monkeypatch.setattr(policy, "step", step)
    with signals_raise(), pytest.raises(Terminated):
        simulation.simulate(sc, policy=policy)
    assert len(calls) == 5


def test_commit_raises_a_swallowed_signal_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with signals_raise(), pytest.raises(KeyboardInterrupt):
        with OutputFolder(out, flag="--out", command=["test"]) as folder:
            assert folder.tmp is not None
            (folder.tmp / "summary.json").write_text("{}\n")
            signal_inside_c_callback(signal.SIGINT)
            folder.commit()
    assert sorted(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("sig", "code", "says"), [(signal.SIGTERM, 143, "terminated"),
                                                   (signal.SIGINT, 130, "interrupted")])
def test_pushmpc_run_exits_with_the_signal_and_writes_nothing(tmp_path: Path, monkeypatch,
                                                              capsys, sig: int, code: int,
                                                              says: str) -> None:
    """End to end: the CI run exited 0 and wrote its output folder."""
    from pushmpc import plants
    from pushmpc.cli import main
    from pushmpc.plants.quasistatic import QuasiStaticPlant

    def factory(*args, **kwargs):
        plant = QuasiStaticPlant(*args, **kwargs)
        real, n = plant.step, []

        def step(cmd):
            n.append(1)
            if len(n) == 5:
                signal_inside_c_callback(sig)
            return real(cmd)

        plant.step = step
        return plant

    monkeypatch.setitem(plants._REGISTRY, "quasistatic", factory)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text('name = "s"\nplant = "quasistatic"\nduration = 3.0\n'
                                     '[[task.segments]]\nkind = "line"\nlength = 0.5\n')
    assert main(["run", "s.toml", "--out", "out"]) == code
    err = capsys.readouterr().err.strip()
    last = err.splitlines()[-1]
    assert last.startswith("pushmpc: ") and says in last, err
    assert "Exception ignored" not in err and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
