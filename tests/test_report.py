"""The report stage on a small synthetic run, and Snakemake's HTML report rendered in headless Chromium.

The run's files are written here by hand (the learning stages' outputs in the
shape the stages write them, the evaluation's in its contract), so the test
knows every number the report must show and needs no workflow run. The HTML
report is built by real Snakemake from the real Snakefile over those files
(nothing runs: every output is there, so every job's report(...) outputs are
collected; the jobs' metadata is missing, which Snakemake only warns about).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT, run_pplc

from pplc.report import source

SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")
CONTROLLERS = {"operator": [-1], "pi": [-1], "ddpg": [0, 1, -1], "td3": [0, 1, -1]}
METRICS = ("concentration_pct", "production_m3_h", "violation_s_any", "share_at_goal", "blockages")
#: The figures every rule marks for the HTML report (path under the results root -> category).
REPORT_FIGURES = {
    "raw/fig9.png": "1 Logs",
    "screen/fig10.png": "2 Preprocessing",
    "sdae/reconstruction.png": "2 Preprocessing",
    "som/planes.png": "3 Reward",
    "reward/operator_reward.png": "3 Reward",
    "dynamics/fig11.png": "4 Dynamics",
    "agents/fig12.png": "5 Agents",
    "eval/fig13_learned.png": "6 Evaluation",
    "eval/fig13_plant.png": "6 Evaluation",
    "eval/production_violations.png": "6 Evaluation",
    "eval/validity.png": "6 Evaluation",
    "eval/hour_plant.png": "6 Evaluation",
}


def _png(path: Path, label: str, size=(6, 4)) -> None:
    """A real PNG with its name written large, so a screenshot says which figure it shows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=size)
    ax.plot(np.linspace(0, 1, 50), np.sin(np.linspace(0, 6, 50)))
    ax.set_title(label, fontsize=18)
    fig.savefig(path, dpi=60)
    plt.close(fig)


def _json(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj))


def _metrics(r2, mae, rmse, evs) -> dict:
    return {"r2": r2, "mae": mae, "rmse": rmse, "evs": evs}


def fake_run(root: Path, plant: bool = True, seed_label="-1", worst: bool = True) -> Path:
    """Every file the report reads, in the shape its stage writes it; numbers the tests check."""
    _json(
        root / "screen/selected.json",
        {
            "target": "cv",
            "action": "swing",
            "channels": ["cv", "density", "vacuum", "power"],
            "safety": {"density": "density", "vacuum": "vacuum"},
            "kept_for_safety_only": [],
            "n_candidates": 12,
            "n_kept": 3,
            "n_train": 2880,
            "thresholds": {"pearson": 0.25, "mic": 0.25},
        },
    )
    pd.DataFrame(
        {
            "channel": ["density", "vacuum", "power", "air"],
            "pearson": [0.99, 0.8, 0.61, 0.01],
            "mic": [0.98, 0.5, 0.4, 0.02],
        }
    ).to_csv(root / "screen/scores.csv", index=False)

    def fid(logged, seen, hits):
        return {"logged": logged, "seen": seen, "hits": hits, "recall": hits / logged,
                "precision": hits / seen, "scored": logged >= 20}  # fmt: skip

    _json(root / "sdae/metrics.json", {**_metrics(0.9347, 0.1733, 0.2173, 0.9629), "code_dim": 7,
                                       "train": _metrics(0.98, 0.09, 0.12, 0.98),
                                       "pca": _metrics(0.9003, 0.2074, 0.2507, 0.9402),
                                       "limits": {"r2": {"density": 0.991, "vacuum": 0.975},
                                                  "decoded": {"density": fid(30, 10, 5),
                                                              "vacuum": fid(40, 40, 36),
                                                              "any": fid(60, 50, 41)},
                                                  "logs_median_3s": {
                                                      "density": fid(30, 26, 25), "vacuum": fid(40, 39, 38)
                                                  }}})  # fmt: skip
    (root / "som").mkdir(parents=True)
    pd.DataFrame(
        {"channel": ["vacuum", "density", "power"], "contribution": [0.3, 0.5, 0.2], "rank": [2, 1, 3],
         "plane_correlation": [0.9, 1.0, -0.4], "role": ["safety", "safety", ""],
         "concern": ["vacuum", "density", ""]}
    ).to_csv(root / "som/contributions.csv", index=False)  # fmt: skip
    for arch, r2 in (("improved", 0.9825), ("conventional", 0.9812)):
        rollout = {"10": {"r2": r2 - 0.05}, "60": {"r2": r2 - 0.4}, "definition": "..."}
        _json(root / f"dynamics/{arch}/metrics.json", {**_metrics(r2, 0.07, 0.09, r2), "arch": arch,
              "ensemble": 5 if arch == "improved" else 1, "accuracy": {"value": 0.14}, "rollout": rollout,
              "persistence": _metrics(0.9719, 0.087, 0.118, 0.9719),
              "limits": {"definition": "...", "channels": ["density", "vacuum"],
                         "one_step": {"density": fid(30, 8, 4), "vacuum": fid(40, 30, 24)},
                         "logged_persistence": {"density": fid(30, 25, 21), "vacuum": fid(40, 38, 33)},
                         "rollout_60": {"density": fid(4, 2, 1), "vacuum": fid(10, 5, 2)}}})  # fmt: skip
    rows = []
    for algo, twin in (("td3", True), ("ddpg", False)):
        for seed, ret in ((0, -6.0), (1, -10.0)):
            params = {**source.table4(), "episodes": 3, "buffer_size": 1000, "twin": twin}
            _json(
                root / f"agents/{algo}/seed{seed}/metrics.json",
                {"algo": algo, "seed": seed, "params": params, "reward_tendency": "signed"},
            )
            rows.append({"algo": algo, "seed": seed, "return_last50": ret, "fixed_starts_return": ret - 1,
                         "fixed_starts_violation_steps": 40.0, "operator_fixed_starts_return": -19.5,
                         "operator_fixed_starts_violation_steps": 111.9})  # fmt: skip
    pd.DataFrame(rows).to_csv(root / "agents/summary.csv", index=False)
    fake_eval(root / "eval", plant, seed_label, worst)
    (root / "benchmarks").mkdir()
    for job, s in (("screen", 70.5), ("sdae", 46.25), ("agent_td3", 1351.0)):
        (root / "benchmarks" / f"{job}.tsv").write_text(f"s\th:m:s\tmax_rss\n{s}\t0:00:00\t100\n")
    _json(root / "pi/controller.json", {})  # only so that the evaluate job's inputs resolve
    for rel in REPORT_FIGURES:
        if plant or rel not in (
            "raw/fig9.png",
            "eval/fig13_plant.png",
            "eval/validity.png",
            "eval/hour_plant.png",
        ):
            _png(root / rel, rel)
    return root


def fake_eval(folder: Path, plant: bool = True, seed_label="-1", worst: bool = True) -> None:
    """``eval/summary.csv`` and ``eval/validity.csv`` in the evaluate stage's contract.

    ``worst``: a learned controller's pooled rows name seed 1 as the worst, 0.3 from the pooled mean
    (``False``: a summary written before the worst seed was).
    """
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for e, env in enumerate(("learned", "plant") if plant else ("learned",)):
        for h, horizon in enumerate((500, 3600)):
            for c, (ctrl, seeds) in enumerate(CONTROLLERS.items()):
                for seed in seeds:
                    for m, metric in enumerate(METRICS):
                        mean = 100 * e + 10 * h + c + m / 10 + (0 if seed == -1 else 0.05)
                        label = seed_label if seed == -1 else seed
                        has_worst = seed == -1 and len(seeds) > 1
                        bad = (1, mean + 0.3) if has_worst else (pd.NA, np.nan)
                        rows.append(
                            (ctrl, label, env, horizon, metric, mean, mean - 0.5, mean + 0.5, 20, *bad)
                        )
    columns = ["controller", "seed", "env", "horizon_s", "metric", "mean", "lo", "hi", "n"]
    columns += ["worst_seed", "worst"]
    summary = pd.DataFrame(rows, columns=columns).astype({"worst_seed": "Int64"})
    summary.drop(columns=[] if worst else ["worst_seed", "worst"]).to_csv(folder / "summary.csv", index=False)
    if plant:
        v = [("learned_vs_plant", f, hs, ch, 0.1, 0.2, 0.85, 0.6, 2.0, 19)
             for f in (1.3, 0.7) for hs in (300, 60, 120) for ch in ("density", "vacuum")]  # fmt: skip
        cols = ["env_pair", "factor", "hold_s", "channel", "plant_change_mean", "learned_change_mean"]
        pd.DataFrame(v, columns=[*cols, "sign_agreement", "correlation", "ratio", "n"]).to_csv(
            folder / "validity.csv", index=False
        )


def run_report(root: Path, plant: bool = True):
    figures = [root / rel for rel in REPORT_FIGURES if (root / rel).exists()]
    args = [root / "screen/selected.json", root / "screen/scores.csv", root / "sdae/metrics.json"]
    args += [root / "som/contributions.csv", root / "agents/summary.csv", root / "eval/summary.csv"]
    args += [root / "report", "--dynamics", *sorted(root.glob("dynamics/*/metrics.json"))]
    args += ["--agents", *sorted(root.glob("agents/*/seed*/metrics.json")), "--figures", *figures]
    args += ["--benchmarks", root / "benchmarks"]
    if plant:
        args += ["--validity", root / "eval/validity.csv"]
    return run_pplc("report", *args)


def _section(md: str, title: str) -> str:
    start = md.index(title)
    end = md.find("\n## ", start + 1)
    return md[start : end if end > 0 else None]


def test_report_tables_are_the_run_files_numbers(tmp_path):
    root = fake_run(tmp_path / "results")
    res = run_report(root)
    assert res.returncode == 0, res.stderr
    out = root / "report"
    md = (out / "report.md").read_text()
    # headline: per env and horizon, controller x (production, violations, concentration) with intervals
    headline = _section(md, "## Headline")
    for env, horizon in (("learned", 500), ("learned", 3600), ("plant", 500), ("plant", 3600)):
        assert f"### {env}, {horizon} s" in headline
    plant_long = headline[headline.index("### plant, 3600 s") :]
    # td3 is controller 3, production metric 1: 100 + 10 + 3 + 0.1 (pooled row, not a seed's 113.15),
    # and on the plant its worst seed's mean beside it
    td3 = "| td3 | 113.1 [112.6, 113.6]; worst seed 113.4 | 113.2 [112.7, 113.7]; worst seed 113.5 | "
    assert td3 + "113 [112.5, 113.5]; worst seed 113.3 |" in plant_long
    assert "| operator | 110.1 [109.6, 110.6] |" in plant_long  # no seeds: no worst seed
    assert "; worst seed" not in headline[: headline.index("### plant")]  # the learned env: the pooled figure
    assert "| 112.4 [111.9, 112.9]; worst seed 112.7 |" in md  # the full summary too: ddpg's blockages
    assert plant_long.index("| operator |") < plant_long.index("| pi |") < plant_long.index("| ddpg |")
    csv = pd.read_csv(out / "headline.csv")
    assert set(csv["metric"]) == {"production_m3_h", "violation_s_any", "concentration_pct"}
    assert len(csv) == 2 * 2 * 4 * 3  # env x horizon x controller x metric, pooled rows only
    assert csv.groupby("controller")["worst_seed"].max().fillna(-1).to_dict() == {
        "ddpg": 1, "operator": -1, "pi": -1, "td3": 1
    }  # fmt: skip
    assert "| blockages | 0.4 [-0.1, 0.9] |" in md  # the full summary: every metric
    # validity, sorted by factor and hold
    validity = pd.read_csv(out / "validity.csv")
    assert validity[["factor", "hold_s"]].iloc[0].tolist() == [0.7, 60]
    # the learning stages' tables
    assert "3 of 12 candidate channels kept" in md and "| density | safety: density | 0.99 | 0.98 |" in md
    assert pd.read_csv(out / "sdae.csv")["r2"].tolist() == [0.9347, 0.98, 0.9003]
    assert "held-out R² of 0.99" in md  # the one source value of Table 1 the repository states
    assert "| PCA-7 | held-out | 0.9003 | 0.2074 | 0.2507 | 0.9402 |" in md
    assert pd.read_csv(out / "som.csv")["channel"].tolist() == ["density", "vacuum", "power"]
    dyn = pd.read_csv(out / "dynamics.csv").set_index("model")
    assert dyn.loc["improved", "r2"] == 0.9825 and dyn.loc["conventional", "rollout_r2_60s"] == 0.9812 - 0.4
    assert "persistence (no change)" in dyn.index
    lim = pd.read_csv(out / "limits.csv").set_index(["view", "concern"])
    assert lim.loc[("decoded (SDAE)", "density"), "recall"] == pytest.approx(5 / 30)
    assert lim.loc[("one step (CNN, decoded)", "vacuum"), "precision"] == pytest.approx(24 / 30)
    assert lim.loc[("60 s ahead (CNN, decoded)", "density"), "logged_s"] == 4
    assert lim.loc[("one step, the logs a second late", "vacuum"), "recall"] == pytest.approx(33 / 40)
    assert lim.loc[("the logs, centred 3-s median", "density"), "precision"] == pytest.approx(25 / 26)
    assert len(lim) == 3 + 2 + 2 + 2 + 2  # the conventional model's views are not the agents' world: left out
    assert pd.read_csv(out / "focus_r2.csv")["r2"].tolist() == [0.991, 0.975]
    assert "## Does the learned dredger see the safety limits?" in md
    hyper = pd.read_csv(out / "hyperparameters.csv", keep_default_na=False).set_index("parameter")
    assert list(hyper.columns) == ["source (Table 4)", "td3", "ddpg"]
    assert hyper.loc["episodes"].tolist() == ["1000", "3", "3"]  # the source's value against what ran
    assert hyper.loc["buffer_size", "source (Table 4)"] == ""  # not stated: left blank, not filled
    assert hyper.loc["twin"].tolist()[1:] == ["True", "False"] and hyper.loc["seeds"].tolist()[1:] == [
        "2",
        "2",
    ]
    agents = pd.read_csv(out / "agents.csv").set_index("algo")
    assert agents.loc["td3", "return_last50_mean"] == -8.0 and agents.loc["td3", "return_last50_std"] == 2.0
    assert "with the tendency term `signed`" in _section(md, "## Agents")
    wall = pd.read_csv(out / "wall_time.csv").set_index("job")["s"]
    assert wall.to_dict() == {"agent_td3": 1351.0, "screen": 70.5, "sdae": 46.25, "total": 1467.75}
    # figures: linked relative to report.md, every link resolves
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", md)
    assert len(links) == len(REPORT_FIGURES)
    assert all((out / link).resolve().is_file() for link in links)
    assert "](../eval/fig13_plant.png)" in _section(md, "## Headline")


def test_report_of_own_logs_has_no_plant(tmp_path):
    """A user's logs: only the learned env, no validity; a pooled row spelled ``all`` is pooled too, and
    a summary without the worst seed's columns is read."""
    root = fake_run(tmp_path / "results", plant=False, seed_label="all", worst=False)
    res = run_report(root, plant=False)
    assert res.returncode == 0, res.stderr
    md = (root / "report" / "report.md").read_text()
    assert "### learned, 500 s" in md and "### plant" not in md and "; worst seed" not in md
    assert "Not evaluated: the logs are not the embedded dredger's" in md
    assert len(pd.read_csv(root / "report" / "headline.csv")) == 2 * 4 * 3
    assert pd.read_csv(root / "report" / "validity.csv").empty


def test_a_summary_off_the_contract_is_a_bug_not_a_user_error(tmp_path):
    root = fake_run(tmp_path / "results")
    pd.read_csv(root / "eval/summary.csv").drop(columns="hi").to_csv(root / "eval/summary.csv", index=False)
    res = run_report(root)
    assert res.returncode == 1 and "missing column(s) hi" in res.stderr and "Traceback" in res.stderr


# --- Snakemake's HTML report in headless Chromium -------------------------------------------------------


def chromium() -> str:
    """The headless browser: ``$CHROMIUM`` or the first on PATH; on CI a missing one fails the test."""
    for name in (os.environ.get("CHROMIUM"), "chromium", "chromium-browser", "google-chrome", "chrome"):
        if name and shutil.which(name):
            return shutil.which(name)
    message = "no Chromium: `apt-get install -y chromium` (make setup does it where apt is usable)"
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


def browse(url: str, tmp: Path, *, screenshot: Path | None = None, budget_ms=15000, size="1400,1000"):
    """Load ``url`` in headless Chromium, let its scripts run ``budget_ms`` of virtual time; the DOM after."""
    args = [chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"]
    args += ["--hide-scrollbars", f"--window-size={size}", f"--user-data-dir={tmp / 'chromium-profile'}"]
    args += [f"--virtual-time-budget={budget_ms}", "--no-first-run", "--disable-extensions"]
    args += [f"--screenshot={screenshot}"] if screenshot else ["--dump-dom"]
    res = subprocess.run([*args, url], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


#: Appended to a copy of the report: decodes every embedded figure as the browser does, then opens
#: Fig. 13 (plant) the way a click on it would, so the DOM and the screenshot show a figure in the report.
CHECK_JS = """
<script>
window.addEventListener("load", () => {
  const images = Object.entries(results).filter(([p, r]) => r.mime_type.startsWith("image/"));
  const check = {images: {}, categories: Object.keys(categories)};
  const report = () => {
    const pre = document.createElement("pre");
    pre.id = "pplc-check";
    pre.textContent = JSON.stringify(check);
    document.body.appendChild(pre);
  };
  let pending = images.length + 1;
  const done = () => { if (--pending === 0) report(); };
  for (const [path, r] of images) {
    const img = new Image();
    img.onload = () => { check.images[path] = [img.naturalWidth, img.naturalHeight]; done(); };
    img.onerror = () => { check.images[path] = null; done(); };
    img.src = r.data_uri;
  }
  const [path, shown] = images.find(([p]) => p.endsWith("fig13_plant.png")) || images[0];
  // one state change per tick: React batches setState, and setView reads the state it replaces
  setTimeout(() => app.showCategory("6 Evaluation"), 500);
  setTimeout(() => app.setView({content: "img", contentPath: shown.data_uri}), 1000);
  setTimeout(() => {
    const img = [...document.querySelectorAll("#app img")].find((i) => i.src === shown.data_uri);
    check.shown = img ? [img.naturalWidth, img.naturalHeight] : null;
    check.menu = document.querySelector("#app").innerText;
    done();
  }, 2000);
});
</script>
"""


def test_html_report_shows_every_figure_in_chromium(tmp_path):
    root = fake_run(tmp_path / "results")
    html = tmp_path / "report.html"
    env = {k: v for k, v in os.environ.items() if k not in ("MLFLOW_TRACKING_URI", "MLFLOW_RUN_ID")}
    res = subprocess.run(
        [SNAKEMAKE, "--snakefile", ROOT / "Snakefile", "--directory", tmp_path, "--cores", "1",
         "--configfile", ROOT / "tests/smoke.yaml", "--config", f"results={root}", "--report", html],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    page = html.read_text()
    for caption in ("fig13_plant.rst", "validity.rst", "production_violations.rst", "fig12.rst"):
        first_words = " ".join((ROOT / "workflow/report" / caption).read_text().split()[:4])
        assert first_words in page, caption
    harness = tmp_path / "harness.html"
    head, tail = page.rsplit("</body>", 1)  # the last one: a library's script holds the string too
    harness.write_text(head + CHECK_JS + "</body>" + tail)
    dom = browse(harness.as_uri(), tmp_path)
    check = json.loads(
        re.search(r'<pre id="pplc-check">(.*?)</pre>', dom, re.S).group(1).replace("&quot;", '"')
    )
    expected = {str(root / rel) for rel in REPORT_FIGURES}
    assert set(check["images"]) == expected  # every marked figure is in the report ...
    assert all(
        size and size[0] > 100 and size[1] > 100 for size in check["images"].values()
    )  # ... and decodes
    assert {"1 Logs", "2 Preprocessing", "3 Reward", "4 Dynamics", "5 Agents", "6 Evaluation"} <= set(
        check["categories"]
    )
    assert check["shown"] == check["images"][str(root / "eval/fig13_plant.png")]  # the report's own view
    assert "fig13_plant.png" in check["menu"] and "6 Evaluation" in check["menu"]
    shot = Path(os.environ.get("PPLC_SCREENSHOTS", tmp_path)) / "report_html.png"
    shot.parent.mkdir(parents=True, exist_ok=True)
    browse(harness.as_uri(), tmp_path, screenshot=shot)
    from PIL import Image

    with Image.open(shot) as im:
        assert im.size == (1400, 1000)
        assert np.asarray(im.convert("L")).std() > 10  # not a blank page
