"""report.html with hostile strings: every section and plot survives, no script runs.

Model names, function names, stage reasons and headlines carry payloads that
would end a ``<script>`` early, switch the HTML parser's script states (an HTML
comment opener followed by a script tag), or break JavaScript (U+2028). The page
is rebuilt from a copy of the shared quick run, then checked as text, parsed, and
(where /usr/bin/chromium exists) opened in a real browser.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest

from continuumlab.report.html import SECTIONS, code_script, json_script, write_report

PAYLOADS = [
    "<!--<script>",
    "</script><script>alert(1)</script>",
    "<!--<script>x</script>-->",
    "</SCRIPT ><img src=x onerror=alert(2)>",
    "\u2028\u2029",
    "&amp;&lt;",
    '"onmouseover="alert(3)',
    "'><svg onload=alert(4)>",
    "]]></style><!--",
    "<![CDATA[",
]
#: The hostile model name: every payload that a file name can hold (no "/").
MODEL = "GB" + "".join(p for p in PAYLOADS if "/" not in p)
UNIT = "mm<!--<script></script>\u2028"


@pytest.mark.parametrize("payload", PAYLOADS)
def test_json_script_keeps_the_value_and_drops_every_markup_character(payload):
    doc = {"name": payload, "list": [payload, 1.5], payload: None}
    text = json_script(json.dumps(doc, ensure_ascii=False))
    assert json.loads(text) == doc
    for ch in "<>&\u2028\u2029":
        assert ch not in text


def test_code_script_cannot_end_or_reopen_a_script():
    js = 'var a = "</script><!--<script>";'
    safe = code_script(js)
    assert "</" not in safe and "<!--" not in safe


class _Outline(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.sections: list[str] = []
        self.scripts = 0
        self.handlers: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag == "section":
            self.sections.append(dict(attrs).get("id"))
        if tag == "script":
            self.scripts += 1
        self.handlers += [k for k, _ in attrs if k.startswith("on")]


def _script_bodies(page: str) -> list[str]:
    return re.findall(r"<script[^>]*>(.*?)</script", page, re.S | re.I)


@pytest.fixture(scope="module")
def hostile_report(quick_run, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hostile") / "run"
    shutil.copytree(quick_run, out)
    board = out / "benchmark" / "leaderboard.json"
    text = board.read_text().replace('"GB"', json.dumps(MODEL))
    board.write_text(text.replace('"L1": "mm"', f'"L1": {json.dumps(UNIT)}'))
    models = out / "benchmark" / "models"
    os.rename(models / "GB.skops", models / f"{MODEL}.skops")
    run = json.loads((out / "run.json").read_text())
    for k, stage in enumerate(run["stages"]):
        payload = PAYLOADS[k % len(PAYLOADS)]
        stage["reason"] = payload
        stage["headline"] = {key: f"{v}{payload}" for key, v in stage.get("headline", {}).items()}
    (out / "run.json").write_text(json.dumps(run))
    tf = out / "identify" / "transfer_functions.json"
    doc = json.loads(tf.read_text())
    new = {
        key: f"f{k}{PAYLOADS[k % len(PAYLOADS)]}"[:200] for k, key in enumerate(doc["functions"])
    }
    for key, entry in doc["functions"].items():
        entry["name"] = new[key]  # a function's key is its name: both hostile
    doc["functions"] = {new[key]: entry for key, entry in doc["functions"].items()}
    doc["best"] = new[doc["best"]]
    doc["compacts"] = {model: new[key] for model, key in doc["compacts"].items()}
    tf.write_text(json.dumps(doc))
    write_report(out)
    return out


def test_hostile_strings_leave_every_section_and_script_whole(quick_run, hostile_report):
    page = (hostile_report / "report.html").read_text(encoding="utf-8")
    plain = (quick_run / "report.html").read_text(encoding="utf-8")
    outline = _Outline()
    outline.feed(page)
    assert outline.sections == list(SECTIONS)
    # the same scripts as the untouched page, none opened or closed by the payloads
    assert outline.scripts == plain.count("<script") == page.count("<script")
    assert outline.handlers == []
    for body in _script_bodies(page):
        assert "<!--" not in body and "<script" not in body.lower()
    # the JSON data says the hostile names exactly
    data = [
        json.dumps(json.loads(body), ensure_ascii=False)
        for body in re.findall(r'type="application/json"[^>]*>(.*?)</script', page, re.S)
    ]
    assert len(data) == plain.count('type="application/json"')
    for name in (MODEL, UNIT):
        assert any(json.dumps(name, ensure_ascii=False)[1:-1] in d for d in data)
    # the page's code (the plotly bundle, its own script) is the untouched page's, byte for byte
    code = re.compile(r"<script>(.*?)</script", re.S)
    assert code.findall(page) == code.findall(plain)


CHROMIUM = Path("/usr/bin/chromium")


def test_hostile_report_in_a_real_browser(hostile_report):
    if not CHROMIUM.exists():
        pytest.skip(reason="no /usr/bin/chromium (install it with: apt-get install -y chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright (dev extra) missing")
    args = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=args)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.set_default_timeout(180_000)  # a 5 MB page on a loaded machine
            dialogs: list[str] = []
            errors: list[str] = []
            page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto((hostile_report / "report.html").resolve().as_uri())
            page.wait_for_load_state("load")
            for plot in ("plot-robot", "plot-surfaces", "plot-shapes"):
                page.wait_for_selector(f"#{plot}[data-rendered='true']", timeout=180_000)
            ids = page.evaluate(
                "Array.from(document.querySelectorAll('main > section')).map(s => s.id)"
            )
            assert ids == list(SECTIONS)
            names = page.evaluate(
                "Array.from(document.querySelectorAll('#leaderboard-table tbody tr'))"
                ".map(r => r.cells[0].textContent)"
            )
            assert MODEL in [n.strip() for n in names] or MODEL.strip() in names
            # the page's own scripts only: 4 JSON specs, the print hook, the packed plotly,
            # the script that inflates it and draws the plots, and plotly as it inflated it
            assert page.evaluate("document.querySelectorAll('script').length") == 8
            assert dialogs == [] and errors == []
        finally:
            browser.close()
