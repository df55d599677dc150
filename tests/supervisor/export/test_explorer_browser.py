"""The explorer page in a real headless Chromium (selenium + chromedriver).

The page is built from the quadruped's supervisor and a short real learning run; what it
shows is compared with the library: the allowed actions of a clicked state with
``Supervisor.allowed_names``, a removed action's reason with
``supervisor.analysis.explain``, the CTL path with ``supervisor.analysis.ctl.check``, an
action's outcomes with ``Supervisor.successors``, the run's cycles with ``deds gait``.
Skipped when Chromium, chromedriver or selenium is absent.

``python -m tests.supervisor.export.test_explorer_browser PAGE.html SHOT.png`` takes the
screenshot in docs/img/explorer.png from a page (see docs/explorer.md).
"""

from __future__ import annotations

import json
import random
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from supervisor import compile_spec, load_spec, loads_spec
from supervisor.analysis.ctl import ModelChecker
from supervisor.analysis.ctl_syntax import parse_ctl
from supervisor.analysis.explain import explain_action, explain_state
from supervisor.automaton import Supervisor
from supervisor.cli import main
from supervisor.export.explorer import build_explorer
from tests.supervisor.export.test_explorer import CHAIN, QUADRUPED, SMALL, learn_abstract

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def _missing() -> str | None:
    """Why the browser tests cannot run here (None: they can)."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[dev]')"
    if not any(shutil.which(n) for n in CHROMIUM_NAMES):
        return "Chromium is not installed (apt-get install chromium chromium-driver)"
    if shutil.which("chromedriver") is None:
        return "chromedriver is not installed (apt-get install chromium-driver)"
    return None


pytestmark = [pytest.mark.browser,
              pytest.mark.skipif(_missing() is not None, reason=str(_missing()))]


def start_chromium(width: int = 1500, height: int = 900) -> Any:
    """A headless Chromium under chromedriver, offline, with a fresh profile."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
                f"--window-size={width},{height}",
                f"--user-data-dir={tempfile.mkdtemp(prefix='deds-chromium-')}"):
        opts.add_argument(arg)
    opts.binary_location = next(str(shutil.which(n)) for n in CHROMIUM_NAMES if shutil.which(n))
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(shutil.which("chromedriver"))), options=opts)
    driver.set_page_load_timeout(60)
    return driver


def open_page(driver: Any, path: Path) -> None:
    from selenium.webdriver.support.ui import WebDriverWait

    driver.get(path.resolve().as_uri())
    WebDriverWait(driver, 30).until(
        lambda d: d.execute_script("return document.body.dataset.ready") == "1")
    severe = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not severe, severe


def click_state(driver: Any, state: int) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    driver.find_element(By.ID, f"n-{state}").click()
    WebDriverWait(driver, 10).until(lambda d: d.find_element(By.ID, "panel")
                                    .get_attribute("data-state") == str(state))


def allowed_in_panel(driver: Any) -> list[str]:
    from selenium.webdriver.common.by import By

    return [li.get_attribute("data-action")
            for li in driver.find_elements(By.CSS_SELECTOR, "#allowed > li[data-action]")]


@pytest.fixture(scope="module")
def driver() -> Iterator[Any]:
    d = start_chromium()
    yield d
    d.quit()


@pytest.fixture(scope="module")
def quad() -> Supervisor:
    return compile_spec(load_spec(QUADRUPED))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return learn_abstract(tmp_path_factory.mktemp("run") / "turn")


@pytest.fixture(scope="module")
def page(quad: Supervisor, run_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("page") / "explorer.html"
    out.write_text(build_explorer(quad, ctl=["EF p4", "AF p4", "AG (p1 | p5)"], run=run_dir,
                                  source=str(QUADRUPED)), encoding="utf-8")
    return out


@pytest.fixture
def on_page(driver: Any, page: Path) -> Any:
    open_page(driver, page)
    return driver


def test_clicked_state_lists_exactly_the_allowed_actions(on_page: Any, quad: Supervisor) -> None:
    from selenium.webdriver.common.by import By

    rng = random.Random(1)
    for s in [quad.initial[0], *rng.sample(quad.states, 5)]:
        click_state(on_page, s)
        assert allowed_in_panel(on_page) == list(quad.allowed_names(s))
        rows = on_page.find_elements(By.CSS_SELECTOR, "#valuation tr.t td.mono")
        assert [r.text for r in rows] == list(quad.spec.true_in(s))
        assert on_page.find_element(By.ID, "state-label").text == quad.spec.format_state(s)


def test_removed_action_shows_the_reason_explain_gives(on_page: Any, quad: Supervisor) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    s = quad.initial[0]
    click_state(on_page, s)
    removed = [a for a in range(len(quad.spec.actions)) if a not in quad.allowed(s)]
    by_code: dict[str, int] = {}
    for a in removed:
        by_code.setdefault(explain_action(quad, s, a).code, a)
    assert {"pre", "transient"} <= set(by_code)
    picks = [*by_code.values(), *random.Random(2).sample(removed, 4)]
    select = Select(on_page.find_element(By.ID, "removed-select"))
    assert len(select.options) - 1 == len(removed)  # the first option is the prompt
    for a in picks:
        select.select_by_value(str(a))
        reason = on_page.find_element(By.CSS_SELECTOR, "#reason .text").text
        assert reason == explain_action(quad, s, a).text


def test_ctl_path_is_highlighted(on_page: Any, quad: Supervisor) -> None:
    from selenium.webdriver.common.by import By

    mc = ModelChecker(quad)
    for formula in ("EF p4", "AF p4"):
        on_page.find_element(By.CSS_SELECTOR, f'.ctl-result[data-formula="{formula}"]').click()
        res = mc.check(parse_ctl(formula, quad.spec.predicate_names))
        assert res.path
        steps = on_page.find_elements(By.CSS_SELECTOR, "#ctl-steps > li")
        assert [int(li.get_attribute("data-state")) for li in steps] == [
            st.state for st in res.path]
        marked = {int(e.get_attribute("data-state"))
                  for e in on_page.find_elements(By.CSS_SELECTOR, ".node.onpath")}
        assert marked == {st.state for st in res.path}
        edges = on_page.find_elements(By.CSS_SELECTOR, "#highlights path.edge.ctl")
        assert len(edges) >= len(res.path) - 1
        sat = on_page.find_elements(By.CSS_SELECTOR, ".node.sat")
        assert len(sat) == len(res.satisfying)


def test_allowed_action_lists_its_outcomes_with_estimates(on_page: Any, quad: Supervisor,
                                                         run_dir: Path) -> None:
    from selenium.webdriver.common.by import By

    rows = [json.loads(x) for x in (run_dir / "log.jsonl").read_text().splitlines()]
    s, a = rows[-1]["s"], rows[-1]["a"]  # a pair the run tried
    n = sum(1 for r in rows if (r["s"], r["a"]) == (s, a))
    seen = {r["s2"]: sum(1 for q in rows if (q["s"], q["a"], q["s2"]) == (s, a, r["s2"]))
            for r in rows if (r["s"], r["a"]) == (s, a)}
    click_state(on_page, s)
    name = quad.spec.actions[a].name
    li = on_page.find_element(By.CSS_SELECTOR, f'#allowed > li[data-index="{a}"]')
    assert li.get_attribute("data-action") == name
    li.find_element(By.CSS_SELECTOR, ".name").click()
    outs = li.find_elements(By.CSS_SELECTOR, ".outcomes li[data-state]")
    assert [int(o.get_attribute("data-state")) for o in outs] == list(quad.successors(s, a))
    for o in outs:
        t = int(o.get_attribute("data-state"))
        if t in seen:
            assert f"p̂={seen[t] / n:.2f}" in o.text
    greedy = on_page.find_element(By.ID, "greedy").text
    assert greedy.startswith("greedy action of the run")


def test_run_cycles_and_learning_curve(on_page: Any, run_dir: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    from selenium.webdriver.common.by import By

    capsys.readouterr()
    assert main(["gait", str(run_dir), "--json"]) == 0
    gait = json.loads(capsys.readouterr().out)
    items = on_page.find_elements(By.CSS_SELECTOR, "#cycles > li.cycle")
    assert [li.get_attribute("data-name") for li in items] == [c["name"] for c in gait]
    assert gait, "the run has a cycle to highlight"
    items[0].click()
    spec = load_spec(QUADRUPED)
    marked = {int(e.get_attribute("data-state"))
              for e in on_page.find_elements(By.CSS_SELECTOR, ".node.oncycle")}
    assert marked == {spec.parse_state(x) for x in gait[0]["states"]}
    assert on_page.find_elements(By.CSS_SELECTOR, "#highlights path.edge.policy")
    width = on_page.execute_script("return document.getElementById('curve').naturalWidth")
    assert width > 100


@pytest.mark.parametrize("initial", ["~x & ~y & ~dead", "y & ~x & ~dead", "dead"])
def test_removed_states_show_the_reasons_explain_gives(driver: Any, tmp_path: Path,
                                                       initial: str) -> None:
    """The removal chain: {x} in round 1, {y} in round 2; from {y} (removed) or {dead}
    (unsafe) the spec is unrealizable and the supervisor has no state."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    text = CHAIN.replace('initial = "~x & ~y & ~dead"', f"initial = {json.dumps(initial)}")
    sup = compile_spec(loads_spec(text))
    assert sup.realizable == (initial == "~x & ~y & ~dead")
    page = tmp_path / "chain.html"
    page.write_text(build_explorer(sup), encoding="utf-8")
    open_page(driver, page)
    listed = [int(li.get_attribute("data-state"))
              for li in driver.find_elements(By.CSS_SELECTOR, "#removed-states li[data-state]")]
    expected = [r.state for r in sup.removed]
    expected += [u for u in sup.unrealizable if u not in expected]
    assert listed == expected and listed
    assert len(driver.find_elements(By.CSS_SELECTOR, ".node")) == sup.n_states
    for s in listed:
        driver.find_element(By.CSS_SELECTOR, f'#removed-states li[data-state="{s}"]').click()
        def panel_shows(d: Any, s: int = s) -> bool:
            return bool(d.find_element(By.ID, "panel").get_attribute("data-state") == str(s))

        WebDriverWait(driver, 10).until(panel_shows)
        exp = explain_state(sup, s)
        assert driver.find_element(By.ID, "status-text").text == exp.text.splitlines()[0]
        driver.find_element(By.CSS_SELECTOR, "#removed-all summary").click()
        WebDriverWait(driver, 10).until(
            lambda d: d.find_elements(By.CSS_SELECTOR, "#removed-all li[data-action]"))
        shown = [li.text for li in driver.find_elements(By.CSS_SELECTOR,
                                                         "#removed-all li[data-action]")]
        assert shown == [r.text for r in exp.actions]


@pytest.mark.parametrize("label", ["it's \"safe\" \\ here", "it's safe", "Φ ◁ \"q\"", "tab\there"])
def test_reason_text_quotes_labels_as_explain_does(driver: Any, tmp_path: Path,
                                                   label: str) -> None:
    """explain prints a constraint's label with Python's repr(); the page must too."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    text = CHAIN.replace('safety = ["~dead"]',
                         f"safety = [{{ expr = \"~dead\", name = {json.dumps(label)} }}]")
    sup = compile_spec(loads_spec(text))
    assert sup.spec.safety[0].label == label
    page = tmp_path / "labels.html"
    page.write_text(build_explorer(sup), encoding="utf-8")
    open_page(driver, page)
    x = sup.spec.parse_state("x")
    driver.find_element(By.CSS_SELECTOR, f'#removed-states li[data-state="{x}"]').click()
    die = sup.spec.action_index("die")
    Select(driver.find_element(By.ID, "removed-select")).select_by_value(str(die))
    want = explain_action(sup, x, die)
    assert want.constraint == label
    assert driver.find_element(By.CSS_SELECTOR, "#reason .text").text == want.text


def test_large_supervisor_opens_on_a_projection(driver: Any, tmp_path: Path) -> None:
    from selenium.webdriver.common.by import By

    names = [f"a{i}" for i in range(10)]
    text = "[predicates]\n" + "".join(f'{n} = "bit {n}"\n' for n in names)
    text += "".join(f'[[actions]]\nname = "flip_{n}"\nmodifies = ["{n}"]\n' for n in names)
    sup = compile_spec(loads_spec(text))
    assert sup.n_states == 1024
    out = tmp_path / "big.html"
    out.write_text(build_explorer(sup), encoding="utf-8")
    open_page(driver, out)
    notice = driver.find_element(By.ID, "notice").text
    assert "1,024 states are more than the page draws one by one (400)" in notice
    assert "projection on a0, a1, a2, a3, a4, a5" in notice
    assert len(driver.find_elements(By.CSS_SELECTOR, ".node")) == 64
    driver.find_element(By.ID, "q-5").click()  # the class {a0, a2}: 16 states
    members = driver.find_elements(By.CSS_SELECTOR, "#members .statelink")
    assert sorted(int(m.get_attribute("data-state")) for m in members) == [
        s for s in sup.states if s & 0b111111 == 5]
    members[0].click()
    assert allowed_in_panel(driver) == [f"flip_{n}" for n in names]


def test_viewer_opens_a_compiled_supervisor_file(driver: Any, page: Path,
                                                 tmp_path: Path) -> None:
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    small = compile_spec(load_spec(SMALL))
    for successors in (True, False):
        path = tmp_path / f"small-{successors}.json"
        argv = ["compile", str(SMALL), "-o", str(path)] + (["--successors"] * successors)
        assert main(argv) == 0
        open_page(driver, page)
        driver.find_element(By.ID, "file-input").send_keys(str(path))
        WebDriverWait(driver, 20).until(
            lambda d: d.find_element(By.ID, "title").text.startswith("quadruped_small"))
        s = small.states[7]
        click_state(driver, s)
        assert allowed_in_panel(driver) == list(small.allowed_names(s))
        li = driver.find_element(By.CSS_SELECTOR, "#allowed > li[data-action]")
        li.find_element(By.CSS_SELECTOR, ".name").click()
        outs = [int(o.get_attribute("data-state"))
                for o in li.find_elements(By.CSS_SELECTOR, ".outcomes li[data-state]")]
        notice = driver.find_element(By.ID, "notice").text
        if successors:
            assert outs == list(small.successors(s, small.allowed(s)[0]))
        else:
            assert outs == [] and "lists no successor sets" in notice
        assert "Explanations of removed actions are not in a supervisor file" in notice


def take_screenshot(page: Path, shot: Path) -> None:
    """The docs' screenshot: a state on the learned gait's first cycle, that cycle and an
    action's outcomes highlighted, the EF p4 witness shown."""
    from selenium.webdriver.common.by import By

    d = start_chromium(1500, 860)
    try:
        open_page(d, page)
        cycles = d.find_elements(By.CSS_SELECTOR, "#cycles > li.cycle")
        if cycles:
            cycles[0].click()
        first = d.execute_script("const m = window.dedsExplorer.model(); "
                                 "return m.run && m.run.cycles.length ? m.run.cycles[0].states[0]"
                                 " : m.states[0];")
        click_state(d, int(first))
        greedy = d.find_elements(By.CSS_SELECTOR, "#allowed > li.greedy .name")
        if greedy:
            greedy[0].click()
        ctl = d.find_elements(By.CSS_SELECTOR, ".ctl-result")
        if ctl:
            ctl[0].click()
        d.execute_script("document.getElementById('panel').scrollTop = 0;"
                         "document.getElementById('controls').scrollTop = 0;")
        png = d.get_screenshot_as_png()
    finally:
        d.quit()
    from supervisor.fileio import atomic_write_bytes

    try:  # a palette PNG is a quarter of the size (pillow comes with the sim extra)
        import io

        from PIL import Image

        img = Image.open(io.BytesIO(png)).convert("RGB").quantize(colors=128)
        buf = io.BytesIO()
        img.save(buf, format="PNG", optimize=True)
        png = buf.getvalue()
    except ImportError:
        pass
    atomic_write_bytes(shot, png)


if __name__ == "__main__":  # pragma: no cover - a maintainer's tool for docs/img
    if len(sys.argv) != 3:
        sys.exit("usage: python -m tests.supervisor.export.test_explorer_browser PAGE SHOT.png")
    take_screenshot(Path(sys.argv[1]), Path(sys.argv[2]))
