"""The docs' tables are rendered from the committed snapshot (pplc.report.snapshot), never typed."""

import subprocess
import sys

import pandas as pd
import pytest
from conftest import ROOT

from pplc.report import snapshot


def test_the_readme_and_docs_tables_equal_the_snapshot():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    names = [name for page in pages for name, _ in snapshot.blocks(page.read_text(encoding="utf-8"))]
    assert {"front", "evaluation"} <= set(names)  # the README's first screen and its evaluation table
    assert snapshot.stale_blocks(pages, ROOT / snapshot.SNAPSHOT) == []


def test_a_block_is_rendered_from_the_csv_and_a_changed_figure_is_stale(tmp_path):
    rows = []
    for c, prod, viol in (("operator", 719.4, 288.2), ("td3", 710.2, 1521.25)):
        for env, h in snapshot.SETTINGS:
            for metric, mean in (("production_m3_h", prod), ("violation_s_any", viol)):
                rows.append(
                    dict(controller=c, env=env, horizon_s=h, metric=metric, mean=mean, lo=0, hi=1, n=20)
                )
    pd.DataFrame(rows).to_csv(tmp_path / "headline.csv", index=False)
    (tmp_path / "run.json").write_text('{"commit": "abcdef0123", "date": "2026-12-19"}')
    table = snapshot.render("front", tmp_path)
    assert "| operator | 719 | 288 | 719 | 288 | 719 | 288 |" in table
    assert "| TD3 | 710 | 1,521 |" in table and "`abcdef0`" in table
    page = tmp_path / "page.md"
    page.write_text(f"text\n<!-- snapshot:front -->\n{table}<!-- /snapshot:front -->\nmore\n")
    assert snapshot.stale_blocks([page], tmp_path) == []
    page.write_text(page.read_text().replace("1,521", "1,400"))
    assert snapshot.stale_blocks([page], tmp_path) == [f"{page}: front"]
    assert "1,521" in snapshot.refresh(page.read_text(), tmp_path)
    with pytest.raises(KeyError, match="unknown snapshot block"):
        snapshot.render("nothing", tmp_path)


def test_update_docs_check_passes_on_the_repository():
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "update_docs.py"), "--check"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
