"""The study report: Wilson intervals, paired bootstrap coverage, Markdown/CSV/HTML/JSON."""

from __future__ import annotations

import json
import math
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from sailnav.study import study as study_mod
from sailnav.study.spec import load_study
from sailnav.study.stats import paired_difference, paired_ratio, wilson_interval
from sailnav.study.study import gather

DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny_scenario.toml"


# ------------------------------------------------------------------ statistics
def test_wilson_interval_known_values():
    # 8 of 10 at 95 %: the textbook Wilson score interval (0.4902, 0.9433)
    lo, hi = wilson_interval(8, 10, 0.95)
    z = 1.959963984540054
    p, n = 0.8, 10
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert lo == pytest.approx(c - h, abs=1e-12) and hi == pytest.approx(c + h, abs=1e-12)
    assert (round(lo, 4), round(hi, 4)) == (0.4902, 0.9433)
    # 0 of n: [0, z^2 / (n + z^2)]
    lo, hi = wilson_interval(0, 10, 0.95)
    assert lo == 0.0 and hi == pytest.approx(z * z / (10 + z * z), abs=1e-12)
    lo, hi = wilson_interval(10, 10, 0.95)
    assert hi == 1.0 and lo == pytest.approx(10 / (10 + z * z), abs=1e-12)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_paired_bootstrap_interval_covers_the_true_mean_difference():
    rng = np.random.default_rng(7)
    true = 0.7
    hits, n_rep = 0, 300
    for i in range(n_rep):
        base = rng.normal(10.0, 3.0, size=40)            # shared by the pair (the seed)
        a = base + true + rng.normal(0.0, 1.0, size=40)
        b = base + rng.normal(0.0, 1.0, size=40)
        d = paired_difference(a, b, seed=0, label=f"rep{i}", n_boot=1000)
        hits += d["mean_lo"] <= true <= d["mean_hi"]
    assert hits / n_rep >= 0.88, hits / n_rep
    # pairing matters: the paired interval is far narrower than the spread of the runs
    assert d["mean_hi"] - d["mean_lo"] < 1.5


def test_paired_ratio_known_values_and_coverage():
    # a exactly 5 % above b on every seed: the ratio and both ends of its interval are 5 %
    b = np.linspace(40.0, 80.0, 25)
    r = paired_ratio(1.05 * b, b, seed=0, label="exact")
    assert r["n"] == 25
    assert r["rel"] == pytest.approx(0.05, abs=1e-12)
    assert r["rel_lo"] == pytest.approx(0.05, abs=1e-12)
    assert r["rel_hi"] == pytest.approx(0.05, abs=1e-12)
    assert r["rel_median"] == pytest.approx(0.05, abs=1e-12)
    # one long run moves the ratio of means, not the median pair
    a = b.copy()
    a[0] += 400.0
    r = paired_ratio(a, b, seed=0, label="long")
    assert r["rel"] == pytest.approx(400.0 / b.sum(), rel=1e-12)
    assert r["rel_median"] == 0.0
    # pairs with a NaN on either side are dropped; one pair has no interval; mean(b) = 0
    r = paired_ratio([np.nan, 2.0, 3.0], [1.0, 1.0, np.nan], seed=0, label="one")
    assert r["n"] == 1 and r["rel"] == pytest.approx(1.0) and math.isnan(r["rel_lo"])
    assert math.isnan(paired_ratio([1.0, 2.0], [0.0, 0.0], seed=0, label="zero")["rel"])
    # coverage of the ratio of means: a = (1 + q) * base + noise, b = base + noise
    rng = np.random.default_rng(11)
    q, hits, n_rep = 0.04, 0, 300
    for i in range(n_rep):
        base = rng.normal(60.0, 8.0, size=40)
        a = (1 + q) * base + rng.normal(0.0, 1.5, size=40)
        bb = base + rng.normal(0.0, 1.5, size=40)
        # the true ratio of the population means is 1 + q
        rr = paired_ratio(a, bb, seed=0, label=f"cov{i}", n_boot=1000)
        hits += rr["rel_lo"] <= q <= rr["rel_hi"]
    assert hits / n_rep >= 0.88, hits / n_rep


# ------------------------------------------------------------------ the report
def _fake_study(tmp_path: Path):
    text = f"""
name = "rep"
n_seeds = 12
pairs = [["good", "bad"]]
[[controllers]]
kind = "los"
label = "good"
[[controllers]]
kind = "los"
label = "bad"
los = {{ corridor = 4.0 }}
[matrix]
base = "{TINY}"
[[matrix.axes]]
name = "wind"
levels = [{{ name = "w1" }}, {{ name = "w2", overrides = {{ wind = {{ speed = 5.0 }} }} }}]
[[scenarios]]
path = "{TINY}"
name = "extra"
[output]
keep = ["x", "y"]
"""
    p = tmp_path / "rep.toml"
    p.write_text(text)
    return load_study(p)


def _records(st, tmp_path: Path, write: bool = False):
    rng = np.random.default_rng(3)
    recs = []
    for t in st.tasks():
        good = t.controller == "good"
        arrived = bool(rng.random() < (0.9 if good else 0.2))
        metrics = {"arrived": float(arrived),
                   "arrival_time": (40.0 if good else 50.0) + rng.random() if arrived
                   else float("nan"),
                   "min_distance": (1.0 if good else 6.0) + rng.random(),
                   "final_distance": 5.0, "time_low_controllability": 0.75,
                   "time_low_controllability_stalled": 0.25,
                   "time_low_controllability_sailing": 0.5,
                   "fallbacks": float(rng.integers(0, 2))}
        rec = {**study_mod._base_record(t), "status": "arrived" if arrived else "completed",
               "message": "", "error": "", "metrics": metrics, "events": {},
               "trajectory": {"time_step": t.time_step, "n": 3,
                              "vars": {"x": [0.0, 1.0, float(t.seed_index)],
                                       "y": [0.0, 0.5, float("nan")]}}}
        recs.append(rec)
        if write:
            study_mod._write_record(tmp_path, rec)
    return recs


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.links, self.tags = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "img":
            self.imgs.append(a.get("src", ""))
        for k in ("href", "src"):
            if k in a and tag != "img":
                self.links.append(a[k])


def test_report_files(tmp_path):
    st = _fake_study(tmp_path)
    res = gather(st, _records(st, tmp_path))
    files = res.report(tmp_path / "out")
    for f in files.values():
        assert f.exists(), f
    page = files["html"].read_text()
    p = _Collect()
    p.feed(page)
    p.close()
    assert "table" in p.tags and len(p.imgs) >= 1
    assert all(src.startswith("data:image/png;base64,") for src in p.imgs)
    assert all(link.startswith("#") for link in p.links)  # page anchors: opens offline
    assert "http://" not in page and "https://" not in page
    # strict JSON, one record per (cell, controller)
    doc = json.loads(files["json"].read_text(),
                     parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert len(doc["records"]) == 3 * 2
    assert {(r["cell"], r["controller"]) for r in doc["records"]} == {
        (c, k) for c in ("w1", "w2", "extra") for k in ("good", "bad")}
    rec = next(r for r in doc["records"] if r["cell"] == "w2" and r["controller"] == "bad")
    assert rec["factors"] == {"wind": "w2"}
    arr = next(c for c in rec["paired"] if c["metric"] == "arrived")
    assert arr["other"] == "good" and arr["mean"] < 0 and arr["better"] == "good"
    assert arr["excludes_zero"] and arr["hi"] < 0
    # the cell table: rates and Wilson intervals from the counts
    import pandas as pd
    cells = pd.read_csv(files["cells"])
    row = cells[(cells.cell == "w1") & (cells.controller == "good")].iloc[0]
    assert row.n == 12 and 0 <= row.arrived <= 12
    assert (row.arrival_lo, row.arrival_hi) == pytest.approx(
        wilson_interval(int(row.arrived), 12))
    # time to arrival in per cent of the other's: good arrives at 40-41 s, bad at 50-51 s
    paired = pd.read_csv(files["paired"])
    t = paired[(paired.cell == "w2") & (paired.metric == "arrival_time")].iloc[0]
    assert -0.22 < t.rel < -0.18 and t.rel_lo <= t.rel <= t.rel_hi
    assert paired[paired.metric != "arrival_time"].rel.isna().all()
    tb = next(c for c in rec["paired"] if c["metric"] == "arrival_time")
    # from bad's side: mean(bad) / mean(good) - 1 = 1 / (1 + rel) - 1, the ends swapped
    assert tb["rel"] == pytest.approx(1 / (1 + t.rel) - 1, rel=1e-9)
    assert tb["rel_lo"] == pytest.approx(1 / (1 + t.rel_hi) - 1, rel=1e-9)
    assert {"time_low_controllability_stalled", "time_low_controllability_sailing"} <= set(
        paired.metric)
    assert row.zone_stalled_mean == pytest.approx(0.25) and row.zone_sailing_mean == 0.5
    md = files["markdown"].read_text()
    assert "| w1 | good - bad | good* |" in md
    assert "## Arrival rate per factor level" in md
    fac = pd.read_csv(files["factors"])
    assert set(fac.level) == {"w1", "w2"} and fac.n.max() == 12


def test_gather_reads_slim_records_from_disk(tmp_path):
    st = _fake_study(tmp_path)
    full = _records(st, tmp_path, write=True)
    slim = study_mod.load_records(tmp_path, st.tasks(), slim=True)
    assert all("trajectory" not in r for r in slim.values())
    a = gather(st, full).ensemble
    b = gather(st, [slim[t.run_id] for t in st.tasks()], tmp_path).ensemble
    np.testing.assert_array_equal(a.x.values, b.x.values)
    np.testing.assert_array_equal(a.y.values, b.y.values)
    np.testing.assert_array_equal(a.min_distance.values, b.min_distance.values)


# ------------------------------------------------------------------ the page of a study folder
class _Page(HTMLParser):
    """Every image source, link target and element id of a page; fails on unbalanced tags."""

    VOID = {"meta", "img", "br", "hr", "link", "input"}

    def __init__(self):
        super().__init__()
        self.imgs, self.hrefs, self.ids, self.stack, self.details = [], [], set(), [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "img":
            self.imgs.append((a.get("src", ""), self.details[-1] if self.details else None))
        if "href" in a:
            self.hrefs.append(a["href"])
        if tag == "details":
            self.details.append(a.get("id"))
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, (tag, self.stack[-3:])
        self.stack.pop()
        if tag == "details":
            self.details.pop()


def _parse(page: str) -> _Page:
    p = _Page()
    p.feed(page)
    p.close()
    assert p.stack == [], p.stack
    return p


def _study_folder(tmp_path: Path) -> Path:
    st = _fake_study(tmp_path)
    res = gather(st, _records(st, tmp_path))
    folder = tmp_path / "study"
    folder.mkdir()
    res.ensemble.to_netcdf(folder / "ensemble.nc")
    return folder


def test_report_page_of_a_finished_study(tmp_path):
    from sailnav.study.report import cell_anchors, report_page

    folder = _study_folder(tmp_path)
    path = report_page(folder)
    assert path == folder / "report.html"
    page = path.read_text()
    p = _parse(page)
    # every figure is embedded; nothing is fetched; every link is an anchor of the page
    assert p.imgs and all(src.startswith("data:image/png;base64,") for src, _ in p.imgs)
    assert "http://" not in page and "https://" not in page and "<script" not in page
    assert p.hrefs and all(h.startswith("#") and h[1:] in p.ids for h in p.hrefs)
    # one drill-down per cell, each with its trajectory plot and one row per run
    anchors = cell_anchors(["w1", "w2", "extra"])
    assert set(anchors.values()) <= p.ids
    assert {d for _, d in p.imgs if d} == set(anchors.values())
    for cell, anchor in anchors.items():
        assert f"#{anchor}" in p.hrefs
        section = page[page.index(f'<details id="{anchor}">'):]
        section = section[:section.index("</details>")]
        assert f"<summary>{cell}</summary>" in section
        assert section.count("<tr>") == 1 + 12 * 2  # head + 12 seeds x 2 controllers
    # tables only
    assert report_page(folder, tmp_path, figures=False) == tmp_path / "report.html"
    bare = report_page(folder, tmp_path / "elsewhere" / "page.html", figures=False)
    q = _parse(bare.read_text())
    assert q.imgs == [] and set(anchors.values()) <= q.ids
    # every report file, into a folder
    out = tmp_path / "tables"
    page = report_page(folder, out, figures=False, tables=True)
    assert page == out / "report.html"
    for name in ("report.md", "report_cells.csv", "report_paired.csv", "report_factors.csv",
                 "report.json"):
        assert (out / name).is_file(), name
    import pandas as pd

    assert {"rel", "rel_lo", "rel_hi", "rel_median"} <= set(
        pd.read_csv(out / "report_paired.csv").columns)
    from sailnav.errors import ConfigError

    with pytest.raises(ConfigError, match="names a folder"):
        report_page(folder, page, tables=True)


def test_report_page_refuses_what_is_not_a_finished_study(tmp_path):
    from sailnav.errors import ConfigError
    from sailnav.study.report import report_page

    with pytest.raises(ConfigError, match="does not exist"):
        report_page(tmp_path / "nope")
    (tmp_path / "file").write_text("")
    with pytest.raises(ConfigError, match="not a folder"):
        report_page(tmp_path / "file")
    (tmp_path / "half" / "runs").mkdir(parents=True)
    with pytest.raises(ConfigError, match="has not finished"):
        report_page(tmp_path / "half")
    (tmp_path / "other").mkdir()
    with pytest.raises(ConfigError, match="not the output folder"):
        report_page(tmp_path / "other")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "ensemble.nc").write_text("not netcdf")
    with pytest.raises(ConfigError, match="cannot be read"):
        report_page(tmp_path / "bad")


def test_report_command(tmp_path, capsys):
    from sailnav.cli import main

    folder = _study_folder(tmp_path)
    assert main(["report", str(folder), "--no-figures"]) == 0
    assert str(folder / "report.html") in capsys.readouterr().out
    _parse((folder / "report.html").read_text())
    assert main(["report", str(tmp_path / "missing")]) == 2
    assert "STUDY_DIR" in capsys.readouterr().err
    (tmp_path / "blocker").write_text("")
    assert main(["report", str(folder), "--out", str(tmp_path / "blocker" / "r.html")]) == 4
