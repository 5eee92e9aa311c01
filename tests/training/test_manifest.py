"""``iarc-gym tune`` resumes only a folder it wrote itself: the manifest of a run
(iarc_gym.training.manifest) lists the SHA-256 of every file Ray unpickles on a resume,
signed with this user's key, and is checked before Ray reads anything
(docs/training.md, "Resuming a search"). These tests need no running Ray."""

from __future__ import annotations

import json
import pickle

import pytest

from iarc_gym.training import manifest as M


@pytest.fixture(autouse=True)
def key(tmp_path, monkeypatch):
    """This user's key, in the test's folder."""
    path = tmp_path / "keys" / "run.key"
    monkeypatch.setenv(M.KEY_ENV, str(path))
    return path


class _Payload:
    """A pickle that creates ``marker`` when it is loaded."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _run(tmp_path, name="out"):
    """A folder laid out as a Tune run of ``iarc-gym tune`` (``trials/``: the tuner, the
    experiment state, the searcher's state, a trial with its params and a checkpoint)."""
    out = tmp_path / name
    exp = out / "trials"
    trial = exp / "_trial_0"
    (trial / "checkpoint_000000").mkdir(parents=True)
    (exp / "tuner.pkl").write_bytes(pickle.dumps({"tuner": 1}))
    (exp / "experiment_state-2026-01-01_00-00-00.json").write_text('{"trial_data": []}')
    (exp / "basic-variant-state-2026-01-01_00-00-00.json").write_text("{}")
    (exp / ".validate_storage_marker").write_text("")
    (trial / "params.pkl").write_bytes(pickle.dumps({"lr": 1e-3}))
    (trial / "params.json").write_text('{"lr": 0.001}')
    (trial / "result.json").write_text("{}\n")
    (trial / "checkpoint_000000" / "model.zip").write_bytes(b"zip")
    return out


def test_the_files_a_resume_reads_are_listed(tmp_path):
    out = _run(tmp_path)
    rel = [p.relative_to(out).as_posix() for p in M.restore_files(out / "trials")]
    assert rel == [
        "trials/_trial_0/params.pkl",
        "trials/basic-variant-state-2026-01-01_00-00-00.json",
        "trials/experiment_state-2026-01-01_00-00-00.json",
        "trials/tuner.pkl",
    ]
    rel = [p.relative_to(out).as_posix() for p in M.checkpoint_files(out / "trials")]
    assert rel == ["trials/_trial_0/checkpoint_000000/model.zip"]


def test_a_written_manifest_checks_and_its_key_is_the_owner_s_only(tmp_path, key):
    out = _run(tmp_path)
    M.write_manifest(out)
    M.check_manifest(out)
    assert key.stat().st_mode & 0o777 == 0o600
    data = json.loads((out / M.MANIFEST).read_text())
    assert set(data["files"]) == {
        p.relative_to(out).as_posix() for p in M.restore_files(out / "trials")
    }
    assert list(data["checkpoints"]) == ["trials/_trial_0/checkpoint_000000/model.zip"]
    assert M.check_manifest(out) == [] and M.unverified_files(out) == set()
    # files Tune deleted after the last refresh are nothing Ray can read
    (out / "trials" / "_trial_0" / "checkpoint_000000" / "model.zip").unlink()
    (out / "trials" / "basic-variant-state-2026-01-01_00-00-00.json").unlink()
    assert M.check_manifest(out) == []


@pytest.mark.parametrize(
    "attack, names",
    [
        ("tuner", "trials/tuner.pkl changed since"),
        ("params", "trials/_trial_0/params.pkl changed since"),
        ("new_state", "experiment_state-2099-01-01_00-00-00.json is not in"),
        ("new_error", "trials/_trial_0/error.pkl is not in"),
        ("resigned", "is not signed with this user's key"),
        ("no_manifest", "has no manifest.json"),
        ("garbled", "cannot be read"),
    ],
)
def test_a_crafted_folder_is_refused_naming_what_differs(tmp_path, attack, names):
    out = _run(tmp_path)
    M.write_manifest(out)
    exp = out / "trials"
    marker = tmp_path / "ran"
    evil = pickle.dumps(_Payload(marker))
    if attack == "tuner":
        (exp / "tuner.pkl").write_bytes(evil)
    elif attack == "params":
        (exp / "_trial_0" / "params.pkl").write_bytes(evil)
    elif attack == "new_state":
        (exp / "experiment_state-2099-01-01_00-00-00.json").write_text('{"x": 1}')
    elif attack == "new_error":
        (exp / "_trial_0" / "error.pkl").write_bytes(evil)
    elif attack == "resigned":  # the file swapped and the manifest's hash made to match it
        (exp / "tuner.pkl").write_bytes(evil)
        data = json.loads((out / M.MANIFEST).read_text())
        data["files"]["trials/tuner.pkl"] = M._sha256(exp / "tuner.pkl")
        (out / M.MANIFEST).write_text(json.dumps(data))
    elif attack == "no_manifest":
        (out / M.MANIFEST).unlink()
    else:
        (out / M.MANIFEST).write_text("{garbled")
    with pytest.raises(ValueError, match=names) as e:
        M.check_manifest(out)
    assert "--trust-model" in str(e.value) and "\n" not in str(e.value)
    assert not marker.exists()


def test_a_checkpoint_the_manifest_does_not_vouch_for_stays_unverified(tmp_path):
    """A checkpoint written after the last refresh (a run killed then) or changed since
    is no reason to refuse the resume, but it stays marked unverified, so that best/ is
    never copied from it."""
    out = _run(tmp_path)
    M.write_manifest(out)
    exp = out / "trials" / "_trial_0"
    (exp / "checkpoint_000000" / "model.zip").write_bytes(b"swapped")
    (exp / "checkpoint_000001").mkdir()
    (exp / "checkpoint_000001" / "model.zip").write_bytes(b"late")
    doubtful = M.check_manifest(out)
    assert doubtful == [
        "trials/_trial_0/checkpoint_000000/model.zip",
        "trials/_trial_0/checkpoint_000001/model.zip",
    ]
    M.write_manifest(out, doubtful)
    M.write_manifest(out)  # the refreshes of the resumed run keep the mark
    assert M.unverified_files(out) == set(doubtful)
    assert M.check_manifest(out) == doubtful
    data = json.loads((out / M.MANIFEST).read_text())
    assert not set(doubtful) & set(data["checkpoints"])
    (exp / "checkpoint_000001" / "model.zip").unlink()  # Tune deleting it: the mark goes
    M.write_manifest(out)
    assert M.unverified_files(out) == {doubtful[0]}


def test_a_manifest_of_another_user_is_refused(tmp_path, monkeypatch):
    out = _run(tmp_path)
    M.write_manifest(out)
    monkeypatch.setenv(M.KEY_ENV, str(tmp_path / "another" / "run.key"))
    with pytest.raises(ValueError, match="is not signed with this user's key"):
        M.check_manifest(out)
    M.write_manifest(out)  # that user's tune writing it: their key, made on first use
    M.check_manifest(out)


def _tune(tmp_path, out, *extra):
    from iarc_gym.cli import main

    return main(
        [
            "tune",
            "--env",
            "iarc_gym/Intercept-v0",
            "--samples",
            "1",
            "--steps",
            "64",
            "--out",
            str(out),
            "--quiet",
            *extra,
        ]
    )


def test_tune_refuses_a_crafted_tuner_pkl_before_ray_reads_it(tmp_path, capsys):
    pytest.importorskip("ray")
    out = _run(tmp_path)
    marker = tmp_path / "ran"
    (out / "trials" / "tuner.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    assert _tune(tmp_path, out) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"iarc-gym tune: error: {out} has no manifest.json") and "\n" not in err
    (out / "trials" / "tuner.pkl").write_bytes(pickle.dumps({"tuner": 1}))
    M.write_manifest(out)  # a manifest of the honest folder, then the tuner swapped
    (out / "trials" / "tuner.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    assert _tune(tmp_path, out) == 2
    err = capsys.readouterr().err.strip()
    assert f"{out / 'trials' / 'tuner.pkl'} changed since" in err and "\n" not in err
    assert not marker.exists()


def test_trust_model_resumes_without_the_check(tmp_path, monkeypatch):
    """With ``--trust-model`` the search goes on to Ray (here a stand-in that stops it
    there) though the folder has no manifest."""
    pytest.importorskip("ray")
    from iarc_gym.evaluation import backends

    class Reached(Exception):
        pass

    def connect(*a, **k):
        raise Reached

    monkeypatch.setattr(backends, "connect_ray", connect)
    out = _run(tmp_path)
    with pytest.raises(Reached):
        _tune(tmp_path, out, "--trust-model")
    assert _tune(tmp_path, out) == 2  # without it, refused before Ray


def test_a_fresh_search_refuses_stray_experiment_files(tmp_path, capsys):
    pytest.importorskip("ray")
    out = _run(tmp_path)
    (out / "trials" / "tuner.pkl").unlink()  # no tuner: Tune would start afresh beside them
    assert _tune(tmp_path, out) == 2
    err = capsys.readouterr().err.strip()
    assert "holds files of a Tune experiment but no tuner.pkl" in err


def test_the_refresher_rewrites_the_manifest_when_a_file_changes(tmp_path):
    out = _run(tmp_path)
    r = M.ManifestRefresher(out, period=0.0)
    assert r.refresh() and (out / M.MANIFEST).is_file()
    before = (out / M.MANIFEST).read_text()
    assert not r.refresh()  # nothing changed
    state = out / "trials" / "experiment_state-2026-01-01_00-00-00.json"
    state.write_text('{"trial_data": [1]}')  # Ray saving its state, then a refresh
    assert r.refresh() and (out / M.MANIFEST).read_text() != before
    M.check_manifest(out)
    slow = M.ManifestRefresher(out, period=3600.0)
    assert slow.refresh()  # the first refresh is never throttled
    state.write_text('{"trial_data": [2]}')
    assert not slow.refresh() and slow.refresh(force=True)
    M.check_manifest(out)


def test_the_callback_refreshes_the_run_where_its_trials_are(tmp_path):
    pytest.importorskip("ray")
    from types import SimpleNamespace

    out = _run(tmp_path)
    trials = [SimpleNamespace(storage=SimpleNamespace(experiment_fs_path=str(out / "trials")))]
    cb = M.ManifestCallback(period=0.0)
    cb.on_step_end(iteration=1, trials=trials)
    M.check_manifest(out)
    (out / "trials" / "_trial_0" / "error.pkl").write_bytes(b"x")
    cb.on_experiment_end(trials=trials)
    M.check_manifest(out)
    # Ray pickles the callback into tuner.pkl: it carries no key and no path
    state = pickle.loads(pickle.dumps(cb)).__dict__
    assert state == {"period": 0.0, "_refresher": None}
