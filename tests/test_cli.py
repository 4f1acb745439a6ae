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


def test_unknown_sdae_parameter_is_one_line(tmp_path):
    from conftest import ROLE_ARGS, synthetic_logs

    synthetic_logs().to_csv(tmp_path / "logs.csv", index=False)
    assert run_pplc("ingest", tmp_path / "logs.csv", tmp_path / "clean", *ROLE_ARGS).returncode == 0
    (tmp_path / "selected.json").write_text(
        '{"target": "cv_pct", "action": "swing_m_min", "channels": ["cv_pct"]}'
    )
    res = run_pplc(
        "sdae", tmp_path / "clean", tmp_path / "selected.json", tmp_path / "out", "--params", '{"bogus": 1}'
    )
    assert res.returncode == 2 and "bogus" in res.stderr and "Traceback" not in res.stderr
