"""``leaderboard.html``: the leaderboard as one static page (no server, no network, the script inline).

The header of the run, a selector for the scenario, one table per scenario that sorts by any column when
its header is clicked (numbers by value, a missing value last), the aggregates across scenarios, and
the figures (``figures/*.png`` beside the page). Written by the report beside ``leaderboard.md``;
this module's command writes it again and takes screenshots at a laptop's and a phone's window size
with headless Chromium (``OUT/page_laptop.png``, ``OUT/page_phone.png``):

    python -m brhl_benchmarks.report.page benchmarks/results/leaderboard
"""

from __future__ import annotations

import argparse
import html
import json
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from brhl_benchmarks.metrics import settling_text

FIGURES = (("fig_headline.png", "Headline: normalized IQM and median (1 = PD) of the best entry of each family, "
                                 "held-out and all Track scenarios"),
           ("fig_intervals.png", "E_RMS at iteration K per scenario: the best entry of each family and PD"),
           ("fig_iqm_iterations.png", "Normalized IQM against the iteration, per scenario set, with bootstrap bands"),
           ("fig_iqm_iterations_scenarios.png", "IQM of E_RMS (deg) against the iteration, per scenario"),
           ("fig_settled.png", "Fraction of runs settled below 2° by iteration (censored at K)"),
           ("fig_ranks.png", "Rank distributions of the best entry of each family"),
           ("fig_paired_differences.png", "Paired differences A − B (deg) per scenario for the board's comparisons"),
           ("fig_heatmap.png", "The whole board: entries x scenarios"),
           ("performance_profile.png", "Performance profiles across scenarios"),
           ("normalized_iqm.png", "Normalized IQM across scenarios (1 = PD), hollow: not compared"),
           ("fig3_rms_nominal.png", "Fig. 3: E_RMS against iteration, nominal"),
           ("fig4_rms_white_noise.png", "Fig. 4: E_RMS against iteration, white noise"),
           ("fig2_knee_tracking.png", "Fig. 2: knee tracking, first and last iteration"))

STYLE = """
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1200px; padding: 0 12px; color: #222; }
header p { margin: 4px 0; font-size: 0.9em; }
.scroll { overflow-x: auto; }
table { border-collapse: collapse; font-size: 0.85em; margin: 8px 0 24px; }
th, td { border-bottom: 1px solid #ddd; padding: 4px 8px; text-align: right; white-space: nowrap; }
th:first-child, td:first-child { text-align: left; position: sticky; left: 0; background: #fff; }
th { cursor: pointer; background: #f4f4f4; }
th:first-child { background: #f4f4f4; }
th[aria-sort="ascending"]::after { content: " \\25B2"; }
th[aria-sort="descending"]::after { content: " \\25BC"; }
.in-sample { color: #a15c00; font-size: 0.8em; }
img { max-width: 100%; height: auto; }
figure { margin: 16px 0; }
select { font-size: 1em; margin: 8px 0; }
"""

SCRIPT = """
function sortTable(th) {
  const table = th.closest('table');
  const col = Array.from(th.parentNode.children).indexOf(th);
  const ascending = th.getAttribute('aria-sort') !== 'ascending';
  table.querySelectorAll('th').forEach(h => h.removeAttribute('aria-sort'));
  th.setAttribute('aria-sort', ascending ? 'ascending' : 'descending');
  const body = table.tBodies[0];
  const rows = Array.from(body.rows);
  const key = r => {
    const cell = r.cells[col];
    const v = cell.dataset.value;
    if (v === undefined) return cell.textContent.trim().toLowerCase();
    return v === '' ? null : parseFloat(v);
  };
  rows.sort((a, b) => {
    const x = key(a), y = key(b);
    if (x === null && y === null) return 0;
    if (x === null) return 1;
    if (y === null) return -1;
    const c = x < y ? -1 : x > y ? 1 : 0;
    return ascending ? c : -c;
  });
  rows.forEach(r => body.appendChild(r));
}
function showScenario(name) {
  document.querySelectorAll('section.scenario').forEach(s => { s.hidden = name !== 'all' && s.id !== name; });
}
document.addEventListener('DOMContentLoaded', () => {
  document.querySelectorAll('table.board th').forEach(th => th.addEventListener('click', () => sortTable(th)));
  const select = document.getElementById('scenario');
  select.addEventListener('change', () => showScenario(select.value));
  showScenario(select.value);
});
"""


def _num(value: float | None, digits: int = 2) -> tuple[str, str]:
    """(text, data-value) of a number; a missing or non-finite value sorts last and reads '-'."""
    if value is None or not math.isfinite(value):
        return "-", ""
    return f"{value:.{digits}f}", repr(float(value))


def _cell(text: str, value: str | None = None) -> str:
    attr = "" if value is None else f' data-value="{html.escape(value)}"'
    return f"<td{attr}>{html.escape(text)}</td>"


def _rows(recs: list[dict], k: int) -> list[str]:
    """The table rows of one scenario, with the numbers to sort by."""
    ten = min(10, k)
    out = []
    for r in recs:
        st = r["settling"]["2"]
        settle = settling_text(st)
        censored = st.get("median_censored", st["median"]) if st["settled"] else None
        q = r["rms_deg_at"][str(k)]  # page() keys the iterations as strings, as the JSON file does
        ci = ("deterministic" if r.get("deterministic") else
              f"{q['iqm']:.2f} [{q['ci95'][0]:.2f}, {q['ci95'][1]:.2f}]" if q["n"] else "-")
        label = html.escape(r["entry"])
        if r["terminated_trials"]:
            label += f" ({r['terminated_trials']} trials blew up)"
        if r.get("in_sample"):
            label += ' <span class="in-sample">in-sample</span>'
        at = r["rms_deg_at"]
        cells = [f"<td>{label}</td>",
                 _cell(settle, repr(float(censored)) if censored is not None else ""),
                 *(_cell(*_num(at[str(i)]["mean"] if at[str(i)]["n"] else None)) for i in sorted({1, ten, k})),
                 _cell(ci, repr(float(q["iqm"])) if q["n"] else ""),
                 _cell(*_num(r["peak_err_deg"]["mean"] if r["peak_err_deg"]["n"] else None)),
                 _cell(*_num(r["effort_rms_nm"]["mean"] if r["effort_rms_nm"]["n"] else None, 1)),
                 _cell(*_num(r["max_rise_deg"]["mean"] if r["max_rise_deg"]["n"] else None)),
                 _cell(*_num(r["wall_s_per_iteration"]["mean"] if r["wall_s_per_iteration"]["n"] else None, 3))]
        out.append("<tr>" + "".join(cells) + "</tr>")
    return out


def page(data: dict, figures_present: list[str]) -> str:
    """The page's HTML from the report's data (``leaderboard.json``'s content)."""
    head, protocol = data["header"], data["protocol"]
    k = protocol["iterations"]
    ten = min(10, k)
    aggregates = [{**r, "rms_deg_at": {str(i): v for i, v in r["rms_deg_at"].items()}} for r in data["aggregates"]]
    scenarios = [s for s in protocol["scenarios"] if any(r["scenario"] == s for r in aggregates)]
    columns = ["entry", "settles < 2°", *(f"E_RMS @{i}" for i in sorted({1, ten, k})), f"IQM @{k} [95 % CI]",
               f"peak @{k}", f"effort @{k} (N·m)", "max rise", "s/iteration"]
    physics = head.get("physics")
    lines = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             "<title>BRHL leaderboard</title>", f"<style>{STYLE}</style>", f"<script>{SCRIPT}</script>",
             "</head><body>", "<header><h1>BRHL leaderboard</h1>",
             f"<p>brhl-gym {html.escape(str(head['brhl_gym']))}, commit {html.escape(str(head['commit']))}, "
             f"{html.escape(str(head['date']))}, {html.escape(str(head['cpu']))}, Python "
             f"{html.escape(str(head['python']))}; {head['wall_s']} s.</p>",
             f"<p>Command: <code>{html.escape(str(head['command']))}</code></p>",
             f"<p>Seeds {protocol['seeds']}, K = {k} iterations. E_RMS: the bionic knee's RMS error (deg); values "
             "are means over the seeds' runs; a deterministic cell is one run. Click a column's header to sort "
             "by it.</p>"]
    if physics:
        costs = ", ".join(f"{html.escape(kind)} {us:g} µs" for kind, us in physics["raw_step_us"].items())
        replayed = physics.get("overhead_factor_replayed")
        against = f"; against the cells' own physics replayed raw, {replayed}" if replayed is not None else ""
        lines.append(f"<p>Raw PyBullet control step (random actions): {costs}; overhead factor "
                     f"{physics['overhead_factor']}{against}.</p>")
    lines += ["</header>", '<label for="scenario">Scenario: </label><select id="scenario">',
              '<option value="all">all</option>',
              *(f'<option value="{html.escape(s)}">{html.escape(s)}</option>' for s in scenarios), "</select>"]
    for s in scenarios:
        recs = [r for r in aggregates if r["scenario"] == s]
        recs.sort(key=lambda r: r["rms_deg_at"][str(k)]["iqm"] if r["rms_deg_at"][str(k)]["n"] else math.inf)
        lines += [f'<section class="scenario" id="{html.escape(s)}"><h2>{html.escape(s)}</h2>',
                  '<div class="scroll"><table class="board"><thead><tr>',
                  *(f"<th>{html.escape(c)}</th>" for c in columns), "</tr></thead><tbody>", *_rows(recs, k),
                  "</tbody></table></div></section>"]
    for name, res in (data.get("across_scenarios") or {}).items():
        norm = res.get("normalized")  # absent from boards written before the normalized aggregates
        not_compared = set(res.get("not_compared", []))
        lines += [f"<h2>Across scenarios: {html.escape(name)} ({len(res['seeds'])} seeds x "
                  f"{len(res['scenarios'])} scenarios)</h2>", '<div class="scroll"><table class="board"><thead><tr>',
                  "<th>entry</th><th>training seeds</th><th>runs per scenario</th><th>IQM</th><th>95 % CI</th>"
                  "<th>median</th>" + ("<th>normalized IQM</th><th>95 % CI</th>" if norm else "") + "</tr>"
                  "</thead><tbody>"]
        for e in res["order"]:
            a = res["aggregates"][e]
            t = res.get("training_seeds", {}).get(e, a.get("training_seeds", 1))
            label = e + (" (not compared)" if e in not_compared else "")
            row = (f"<tr><td>{html.escape(label)}</td>{_cell(str(t), repr(float(t)))}"
                   f"{_cell(str(a['runs']), repr(float(a['runs'])))}"
                   f"{_cell(*_num(a['iqm'], 3))}<td>[{a['iqm_ci95'][0]:.3f}, {a['iqm_ci95'][1]:.3f}]</td>"
                   f"{_cell(*_num(a['median'], 3))}")
            if norm:
                n = norm[e]
                row += f"{_cell(*_num(n['iqm'], 3))}<td>[{n['iqm_ci95'][0]:.3f}, {n['iqm_ci95'][1]:.3f}]</td>"
            lines.append(row + "</tr>")
        lines.append("</tbody></table></div>")
        comps = res.get("probability_of_improvement") or []
        if comps:
            lines += ['<div class="scroll"><table class="board"><thead><tr><th>A</th><th>B</th><th>P(A &lt; B)</th>'
                      "<th>95 % CI</th><th>p (Holm)</th><th>paired wins</th><th>95 % CI</th></tr></thead><tbody>"]
            for c in comps:
                p_ci = c.get("p_ci95", c.get("ci95"))
                paired = c.get("paired_win_fraction", c["p_a_better"])
                holm_p = c.get("p_holm")
                lines.append(f"<tr><td>{html.escape(c['a'])}</td><td>{html.escape(c['b'])}</td>"
                             f"{_cell(*_num(c['p_a_better']))}<td>[{p_ci[0]:.2f}, {p_ci[1]:.2f}]</td>"
                             f"{_cell(*_num(holm_p, 4))}{_cell(*_num(paired))}"
                             f"<td>[{c['ci95'][0]:.2f}, {c['ci95'][1]:.2f}]</td></tr>")
            lines.append("</tbody></table></div>")
    for name, caption in FIGURES:
        if name in figures_present:
            lines.append(f'<figure><img src="figures/{name}" alt="{html.escape(caption)}" loading="lazy">'
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    lines.append("</body></html>")
    return "\n".join(lines) + "\n"


def write_page(out: Path) -> Path:
    """``OUT/leaderboard.html`` from ``OUT/leaderboard.json`` and the figures beside it."""
    data = json.loads((out / "leaderboard.json").read_text())
    present = sorted(p.name for p in (out / "figures").glob("*.png")) if (out / "figures").is_dir() else []
    path = out / "leaderboard.html"
    path.write_text(page(data, present))
    return path


WINDOWS = {"laptop": (1366, 900), "phone": (390, 844)}
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--hide-scrollbars")


def screenshots(path: Path) -> list[Path]:
    """Screenshots of the page at each window size of :data:`WINDOWS`, beside it (needs Debian's chromium)."""
    chromium = shutil.which("chromium")
    if chromium is None:
        raise FileNotFoundError("chromium is not installed (Debian: apt-get install chromium)")
    out = []
    for name, (w, h) in WINDOWS.items():
        shot = path.with_name(f"page_{name}.png")
        with tempfile.TemporaryDirectory() as profile:
            subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", f"--window-size={w},{h}",
                            f"--screenshot={shot}", path.resolve().as_uri()], check=True, capture_output=True,
                           timeout=120)
        out.append(shot)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="write leaderboard.html and take its screenshots")
    parser.add_argument("out", type=Path, help="a leaderboard folder (with leaderboard.json)")
    args = parser.parse_args(argv)
    if not (args.out / "leaderboard.json").is_file():
        parser.error(f"{args.out} has no leaderboard.json: give a folder that brhl-bench wrote")
    path = write_page(args.out)
    print(f"saved {path}")
    try:
        for shot in screenshots(path):
            print(f"saved {shot}")
    except (FileNotFoundError, subprocess.SubprocessError) as exc:
        print(f"no screenshots: {exc}", file=sys.stderr)
        return 1
    return 0


__all__ = ["main", "page", "screenshots", "write_page"]


if __name__ == "__main__":
    sys.exit(main())
