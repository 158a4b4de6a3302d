"""``leaderboard.html``: self-contained, a table per scenario, and, in headless Chromium, sorting on a click."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from brhl_benchmarks.cli import run
from brhl_benchmarks.report.page import CHROMIUM_FLAGS

pytestmark = pytest.mark.e2e

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")


@pytest.fixture(scope="module")
def board(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("page") / "board"
    run(["--entries", "pd,open_closed_ilc", "--scenarios", "nominal,white_noise", "--seeds", "0,1,2",
         "--iterations", "3", "--workers", "1", "--no-progress", "--out", str(out)])
    return out


def test_the_page_is_self_contained_with_a_table_per_scenario(board: Path) -> None:
    text = (board / "leaderboard.html").read_text()
    assert text.startswith("<!DOCTYPE html>") and "<script>" in text and "function sortTable" in text
    assert not re.search(r"(src|href)=\"(https?:)?//", text)  # nothing fetched from the network
    for scenario in ("nominal", "white_noise"):
        assert f'<section class="scenario" id="{scenario}">' in text
        assert f'<option value="{scenario}">' in text
    assert 'in-sample</span>' in text  # open_closed_ilc was tuned on both scenarios
    for img in re.findall(r'src="(figures/[^"]+)"', text):
        assert (board / img).is_file()


@pytest.mark.skipif(CHROMIUM is None or DRIVER is None,
                    reason="headless Chromium is not installed (Debian: apt-get install chromium chromium-driver)")
def test_in_chromium_a_click_sorts_the_table_and_nothing_logs_an_error(board: Path, tmp_path: Path) -> None:
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path / 'profile'}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    try:
        driver.get((board / "leaderboard.html").as_uri())
        table = driver.find_element(By.CSS_SELECTOR, "#white_noise table")
        header = table.find_elements(By.TAG_NAME, "th")
        col = next(i for i, th in enumerate(header) if th.text.startswith("E_RMS @3"))

        def column() -> list[float]:
            rows = table.find_elements(By.CSS_SELECTOR, "tbody tr")
            return [float(r.find_elements(By.TAG_NAME, "td")[col].get_attribute("data-value")) for r in rows]

        header[col].click()
        up = column()
        assert up == sorted(up) and header[col].get_attribute("aria-sort") == "ascending"
        header[col].click()
        down = column()
        assert down == sorted(down, reverse=True) and down != up  # two entries that differ
        Select(driver.find_element(By.ID, "scenario")).select_by_value("nominal")
        assert driver.find_element(By.ID, "nominal").is_displayed()
        assert not driver.find_element(By.ID, "white_noise").is_displayed()
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == []
    finally:
        driver.quit()


def test_the_page_command_refuses_a_folder_without_a_board_and_names_it(tmp_path: Path) -> None:
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-m", "brhl_benchmarks.report.page", str(tmp_path)], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 2 and "has no leaderboard.json" in res.stderr and str(tmp_path) in res.stderr


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed")
def test_the_page_command_writes_two_screenshots(board: Path) -> None:
    from brhl_benchmarks.report.page import WINDOWS, main

    assert main([str(board)]) == 0
    for name in WINDOWS:
        shot = board / f"page_{name}.png"
        assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 10_000
