"""What result files record: paths relative to the repository, never the machine's."""

from agents.reporting import ROOT, Provenance, repo_relative


def test_a_records_command_names_repository_paths_relative_to_it():
    argv = ["--out", str(ROOT / "docs" / "results"), f"--models={ROOT / 'models' / 'a.zip'}"]
    command = Provenance.now(argv, script="scripts/evaluate.py").command
    assert str(ROOT) not in command
    assert command == "python scripts/evaluate.py --out docs/results --models=models/a.zip"
    assert repo_relative(str(ROOT)) == "."
    assert repo_relative("/elsewhere/x.zip") == "/elsewhere/x.zip"  # the user's own, kept


def test_a_commit_is_dirty_for_code_changes_not_for_what_the_commands_write(tmp_path, monkeypatch):
    """A sweep resumed in its tracked folder (or a report rebuilt, a model shipped) leaves the
    commit clean; a change to code, tracked outside those outputs, marks it -dirty."""
    import subprocess

    from agents import reporting

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    for path in ("sweeps/match/sweep.json", "docs/results/match.md", "models/m.json", "a.py"):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text("0")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    monkeypatch.setattr(reporting, "ROOT", tmp_path)
    clean = reporting.git_commit()
    assert len(clean) == 7 and not clean.endswith("-dirty")
    for path in reporting.OUTPUT_PATHS:
        next((tmp_path / path).rglob("*.*")).write_text("1")
    assert reporting.git_commit() == clean
    (tmp_path / "a.py").write_text("1")
    assert reporting.git_commit() == f"{clean}-dirty"
    monkeypatch.setattr(reporting, "ROOT", tmp_path / "docs")  # paths from the top still
    assert reporting.git_commit() == f"{clean}-dirty"
    (tmp_path / "a.py").write_text("0")
    assert reporting.git_commit() == clean
