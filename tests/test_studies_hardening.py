"""Issue 20, studies: nothing lost, no silent garbage. ``replace=True`` never deletes a
study another driver runs; a damaged store or journal record is found and named (and
repaired from the journal or redone on request); workers end with their driver; study
names never leave the working directory; sizes have a stated limit; a script without a
``__main__`` guard is told what to do."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import xarray as xr

from eigengait.cli.main import main
from eigengait.studies import (
    StudyError,
    open_results,
    parse_study,
    resume_study,
    run_study,
    show_study,
)
from eigengait.studies.spec import MAX_POINTS
from eigengait.studies.storage import (
    RESULTS,
    RUN_ATTRS,
    StoreRepairedWarning,
    lock_directory,
)

STUDY = """
[study]
name = "strides"
[model]
name = "slip"
[vary.k]
range = [10e3, 40e3]
n = 4
[vary.alpha0]
range = [1.15, 1.25]
n = 3
[analysis]
kind = "simulate"
init = { y = 1.0, vx = 5.0, vy = 0.0 }
until = "apex"
t_max = 3.0
"""
N = 12


def study_part(ds):
    return ds.drop_attrs(deep=False).assign_attrs(
        {k: v for k, v in ds.attrs.items() if k not in RUN_ATTRS}
    )


def same(a, b) -> None:
    xr.testing.assert_identical(study_part(a), study_part(b))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    root = tmp_path_factory.mktemp("ref") / "r"
    return run_study(parse_study(STUDY), root, executor="local", progress=False).dataset


def journal_indices(root: Path) -> list[int]:
    return sorted(json.loads(p.read_text())["index"] for p in (root / "journal").glob("*/*.json"))


def start_driver(tmp_path: Path, *executor: str, slow: float) -> tuple[subprocess.Popen, Path]:
    """``eigengait study run`` of STUDY in a subprocess, each point ``slow`` seconds
    longer; returns once the first point is journalled."""
    root, path = tmp_path / "r", tmp_path / "a.toml"
    path.write_text(STUDY)
    cmd = [sys.executable, "-m", "eigengait.cli.main", "study", "run", str(path), "--out"]
    proc = subprocess.Popen(
        [*cmd, str(root), *executor, "--no-progress"],
        env={**os.environ, "EIGENGAIT_STUDY_SLOW": str(slow)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    end = time.monotonic() + 120
    while not list((root / "journal").glob("*/*.json")):
        if proc.poll() is not None or time.monotonic() > end:
            proc.kill()
            pytest.fail(f"the study driver made no progress: {proc.communicate()}")
        time.sleep(0.05)
    return proc, root


# -- 1. replace=True takes the lock first ------------------------------------------------
def test_replace_refuses_a_directory_another_driver_holds_and_deletes_nothing(tmp_path, reference):
    root = tmp_path / "r"
    run_study(parse_study(STUDY), root, executor="local", progress=False)
    before = sorted(p.relative_to(root) for p in root.rglob("*"))
    other = parse_study(STUDY.replace('name = "strides"', 'name = "other"'))
    lock = lock_directory(root)  # a running driver holds this lock
    try:
        with pytest.raises(StudyError, match="in use by another running study driver"):
            run_study(other, root, executor="local", progress=False, replace=True)
    finally:
        lock.close()
    assert sorted(p.relative_to(root) for p in root.rglob("*")) == before  # nothing deleted
    same(open_results(root), reference)
    # without a competing driver, replace does replace (and keeps the lock file in place)
    res = run_study(other, root, executor="local", progress=False, replace=True)
    assert res.dataset.attrs["study"] == "other" and res.ran == N
    assert journal_indices(root) == list(range(N))


def test_replace_races_a_running_driver_in_another_process(tmp_path, reference):
    other = parse_study(STUDY.replace('name = "strides"', 'name = "other"'))
    proc, root = start_driver(tmp_path, "--executor", "local", slow=0.3)
    try:
        assert proc.poll() is None  # the driver still runs (11 points of 0.3 s to go)
        with pytest.raises(StudyError, match="in use"):
            run_study(other, root, executor="local", progress=False, replace=True)
        _, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert journal_indices(root) == list(range(N))  # every point once, none lost
    same(open_results(root), reference)


# -- 2. a damaged store is found, never read as NaN --------------------------------------
def _chunks(root: Path, var: str) -> list[Path]:
    return sorted(p for p in (root / RESULTS / var).iterdir() if not p.name.startswith("."))


@pytest.mark.parametrize("damage", ["missing", "truncated"])
def test_a_damaged_chunk_is_detected_and_the_dataset_rebuilt_from_the_journal(
    tmp_path, reference, damage
):
    root = tmp_path / "r"
    run_study(parse_study(STUDY), root, executor="local", progress=False)
    chunk = _chunks(root, "t_final")[0]
    if damage == "missing":
        chunk.unlink()
    else:
        chunk.write_bytes(chunk.read_bytes()[:7])
    with pytest.warns(StoreRepairedWarning, match="t_final"):
        ds = open_results(root)
    same(ds, reference)  # the journal's values, not NaN
    with pytest.raises(StudyError, match="damaged"):  # the bare store has no journal
        open_results(root / RESULTS)
    # the report of the directory uses the repaired data; resume rewrites the store
    code = main(["report", str(root), "--out", str(tmp_path / "page"), "--no-progress"])
    assert code == 0
    assert resume_study(root, executor="local", progress=False).ran == 0
    same(open_results(root / RESULTS), reference)


def test_a_store_older_than_its_journal_is_not_returned_as_the_results(tmp_path, reference):
    root = tmp_path / "r"
    run_study(parse_study(STUDY), root, executor="local", progress=False)
    rec = root / "journal" / "00000" / "00000003.json"
    saved = rec.read_text()
    rec.unlink()
    resume_study(root, executor="local", progress=False)  # store and journal agree again
    rec.unlink()  # the journal now holds fewer points than the store
    with pytest.warns(StoreRepairedWarning, match="journal"):
        ds = open_results(root)
    assert int((ds["status"].values != 0).sum()) == N - 1
    rec.write_text(saved)


# -- journal records: named, and redone on request ---------------------------------------
@pytest.mark.parametrize(
    "corrupt",
    [
        lambda t: t[: len(t) // 2],  # a truncated line
        lambda t: json.dumps({**json.loads(t), "metrics": "oops"}),
        lambda t: json.dumps({**json.loads(t), "index": 7}),
        lambda t: json.dumps({**json.loads(t), "status": "great"}),
        lambda t: json.dumps([1, 2]),
        lambda t: "\x00\xff",
    ],
    ids=["truncated", "metrics-oops", "wrong-index", "bad-status", "not-object", "binary"],
)
def test_a_damaged_journal_record_is_named_and_redone_on_request(
    tmp_path, reference, capsys, corrupt
):
    root = tmp_path / "r"
    run_study(parse_study(STUDY), root, executor="local", progress=False)
    rec = root / "journal" / "00000" / "00000004.json"
    rec.write_text(corrupt(rec.read_text()))
    with pytest.raises(StudyError, match=r"00000004\.json.*--redo-damaged"):
        resume_study(root, executor="local", progress=False)
    info = show_study(root)
    assert info["n_damaged"] == 1 and info["done"] == N - 1
    code = main(["study", "resume", str(root), "--executor", "local", "--no-progress", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 2 and "00000004.json" in doc["error"]["message"]
    code = main(["study", "resume", str(root), "--executor", "local", "--redo-damaged"])
    assert code == 0
    assert (root / "damaged" / "00000004.json").is_file()  # kept aside, not deleted
    assert journal_indices(root) == list(range(N))
    same(open_results(root), reference)


# -- 3. workers end with their driver ------------------------------------------------------
def _children() -> dict[int, int]:
    """pid -> parent pid of every process."""
    out = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_bytes()
            except OSError:
                continue
            out[int(d.name)] = int(stat.rsplit(b")", 1)[1].split()[1])
    return out


def _descendants(pid: int) -> set[int]:
    table, found, todo = _children(), set(), [pid]
    while todo:
        p = todo.pop()
        kids = {c for c, pp in table.items() if pp == p}
        todo += list(kids - found)
        found |= kids
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_bytes()
    except OSError:
        return False
    return stat.rsplit(b")", 1)[1].split()[0] not in (b"Z", b"X")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_forkserver_and_tracker_end_with_their_driver(tmp_path, reference, sig):
    proc, root = start_driver(tmp_path, "--executor", "process", "--workers", "2", slow=0.5)
    try:
        helpers = _descendants(proc.pid)  # forkserver, resource tracker, workers
        assert len(helpers) >= 3
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
        end = time.monotonic() + 30
        while any(_alive(p) for p in helpers) and time.monotonic() < end:
            time.sleep(0.1)
        assert not [p for p in helpers if _alive(p)]
    finally:
        if proc.poll() is None:
            proc.kill()
    if sig == signal.SIGTERM:  # handled like Ctrl-C: one clear line, exit 143
        assert proc.returncode == 143 and "terminated" in err and "Traceback" not in err
    done = journal_indices(root)
    assert done == sorted(set(done)) and len(done) < N
    res = resume_study(root, executor="local", progress=False)
    assert res.skipped == len(done) and journal_indices(root) == list(range(N))
    same(res.dataset, reference)


# -- 4. names are never paths ----------------------------------------------------------------
@pytest.mark.parametrize("name", ["/../../escaped", "../up", "a/b", ".hidden", " pad", "x\x00y"])
def test_study_names_that_are_paths_are_refused(tmp_path, capsys, name):
    path = tmp_path / "s.toml"
    path.write_text(STUDY.replace('name = "strides"', f"name = {json.dumps(name)}"))
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        code = main(["study", "run", str(path), "--executor", "local", "--json"])
    finally:
        os.chdir(cwd)
    doc = json.loads(capsys.readouterr().out)
    assert code == 2 and "study.name" in doc["error"]["message"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
    assert not (tmp_path.parent.parent / "escaped").exists()


# -- limits ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("n_k", "message"),
    [(10**10, "vary.k.n: 10000000000 points exceed"), (400_000, "study: 1.2e.06 points")],
)
def test_study_sizes_beyond_the_limit_are_refused_before_any_allocation(n_k, message):
    assert MAX_POINTS == 1_000_000  # the limit docs/studies.md states
    assert parse_study(STUDY.replace("n = 4", "n = 300000")).n_points == 900_000
    with pytest.raises(StudyError, match=f"{message}.*limit of 1,000,000"):
        parse_study(STUDY.replace("n = 4", f"n = {n_k}"))


def test_a_billion_samples_are_refused_with_the_limit():
    text = STUDY.replace("range = [10e3, 40e3]\nn = 4", "uniform = [10e3, 40e3]").replace(
        'name = "strides"', 'name = "s"\nseed = 1\nsamples = 1000000000'
    )
    with pytest.raises(StudyError, match="limit of 1,000,000"):
        parse_study(text)


# -- executors: bad counts, an unreachable scheduler, the dashboard ---------------------------
@pytest.mark.parametrize(
    "args",
    [
        ["--workers", "0"],
        ["--workers", "-2"],
        ["--dask-local", "0"],
        ["--workers", "1_0"],
        ["--scheduler", "tcp://127.0.0.1:1"],
        ["--scheduler", "tcp://nohost"],
        ["--dashboard"],
    ],
)
def test_bad_executor_arguments_exit_2_and_leave_no_directory(tmp_path, capsys, args):
    path, out = tmp_path / "s.toml", tmp_path / "out"
    path.write_text(STUDY)
    code = main(["study", "run", str(path), "--out", str(out), "--json", "--no-progress", *args])
    doc = json.loads(capsys.readouterr().out)
    assert code == 2, doc
    assert not out.exists()
    flag = args[0] if args[0] != "--dashboard" else "--dashboard"
    assert flag in doc["error"]["message"] or "argument" in doc["error"]["message"]


def test_local_dask_cluster_serves_no_dashboard_and_not_on_8787():
    import urllib.error
    import urllib.request

    from eigengait.studies.executors import Dask

    def get(path: str) -> int:
        try:
            with urllib.request.urlopen(f"http://{host}:{port}{path}", timeout=10) as r:
                return r.status
        except urllib.error.HTTPError as err:
            return err.code

    with Dask(n_workers=1) as ex:
        sched = ex.cluster.scheduler
        ((host, port, *_),) = [s.getsockname() for s in sched.http_server._sockets.values()]
        assert host == "127.0.0.1" and port != 8787 and ex.dashboard_link is None
        assert get("/status") == 404  # no dashboard
        assert get("/json/identity.json") == 200  # the scheduler's own JSON answers


# -- plain scripts and the __main__ guard ---------------------------------------------------
SCRIPT = """
from eigengait.studies import parse_study, run_study
TEXT = {text!r}
{body}
"""


@pytest.mark.parametrize("guarded", [False, True])
def test_a_script_without_main_guard_is_told_what_to_do(tmp_path, guarded):
    out = tmp_path / "out"
    call = f"res = run_study(parse_study(TEXT), {str(out)!r}, workers=2, progress=False)"
    body = f'if __name__ == "__main__":\n    {call}\n    print(res.n_ok)' if guarded else call
    script = tmp_path / "plain.py"
    script.write_text(SCRIPT.format(text=STUDY, body=textwrap.dedent(body)))
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    if guarded:
        assert proc.returncode == 0 and proc.stdout.split() == [str(N)], proc.stderr
        return
    assert proc.returncode == 1
    assert 'if __name__ == "__main__":' in proc.stderr and "line 4" in proc.stderr
    assert "worker processes died" not in proc.stderr
    assert not out.exists()
