"""The warm-up compiles exactly the planning kernels (and signatures) that an agent's plans use."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _run(code: str, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
        env={**os.environ, "NUMBA_DISABLE_JIT": "0", **env},  # also under CI's no-JIT run
    )


def test_warm_up_covers_the_kernel_signatures_of_an_episode():
    """After warm_up(), a short episode (several planning cycles, warm-started) adds no
    signature to any planning kernel: the first plan would compile nothing."""
    out = _run(
        """
        import numba
        from semsearch.planning import _kernels as K
        from semsearch.planning.warmup import warm_up

        def signatures():
            return {n: set(map(str, getattr(K, n).signatures)) for n in dir(K)
                    if isinstance(getattr(K, n), numba.core.registry.CPUDispatcher)}

        assert not any(signatures().values())  # nothing compiled or loaded yet
        warm_up()
        warm = signatures()
        assert {"lrtdp", "relaxation_bound", "error_bound", "greedy_closure",
                "build_transitions", "repair_upper_bound"} <= {n for n, s in warm.items() if s}
        from semsearch.eval.benchmark import load_world, start_pose
        from semsearch.eval.episodes import run_episode
        world = load_world("procedural:0", ["Television"])
        res = run_episode(world, start_pose(world, "procedural:0", 0, "Television"), "Television",
                          seed=0, time_budget=4.0)
        assert res.n_cycles >= 2, res.n_cycles
        new = {n: sorted(s - warm[n]) for n, s in signatures().items() if s - warm[n]}
        assert not new, new
        print("ok")
        """,
        SEMSEARCH_WARMUP="0",
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().endswith("ok")


def test_warm_up_thread_is_off_by_environment():
    for env in ({"SEMSEARCH_WARMUP": "0"}, {"SEMSEARCH_WARMUP": "1", "NUMBA_DISABLE_JIT": "1"}):
        out = _run(
            """
            import semsearch.agent
            from semsearch.planning import warmup
            assert warmup._thread is None and warmup.start_warm_up() is None
            print("ok")
            """,
            **env,
        )
        assert out.returncode == 0, out.stdout + out.stderr


def test_a_fork_right_after_import_waits_for_the_warm_up_and_the_child_runs():
    out = _run(
        """
        import os
        import semsearch.agent  # the warm-up thread is running now
        from semsearch.planning import warmup
        t = warmup._thread
        assert t is not None and t.daemon and t.name == "semsearch-warm-up"
        assert warmup.start_warm_up() is None  # once per process
        pid = os.fork()
        if pid == 0:  # no inherited lock: the child imports and compiles/loads kernels itself
            warmup.warm_up()
            os._exit(0)
        assert not warmup._thread.is_alive()  # the fork waited for it
        _, status = os.waitpid(pid, 0)
        assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, status
        print("ok")
        """,
        SEMSEARCH_WARMUP="1",
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().endswith("ok")
