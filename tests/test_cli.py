from conftest import run_pplc


def test_help_lists_the_stages():
    res = run_pplc("--help")
    assert res.returncode == 0
    for stage in ("simulate", "ingest", "screen", "sdae"):
        assert stage in res.stdout


def test_bad_params_json_is_one_line(tmp_path):
    res = run_pplc("screen", tmp_path, tmp_path / "out", "--params", "{not json")
    assert res.returncode == 2
    assert res.stderr.startswith("error: --params is not valid JSON")
    assert "Traceback" not in res.stderr


def test_missing_input_is_one_line(tmp_path):
    res = run_pplc("screen", tmp_path / "nowhere", tmp_path / "out")
    assert res.returncode == 2
    assert res.stderr.strip().endswith("file not found")
    assert "Traceback" not in res.stderr
