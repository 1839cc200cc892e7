"""The documentation runs: every command and Python snippet of the site (mkdocs.yml's nav)
and of the README is executed here, or is marked as not run with its reason, so no page can
promise what the code no longer does.

A fenced block's language says what it is: `bash` (commands, run with bash -e), `python`
(a script), `console` (`$ command` lines, each followed by exactly what it prints), or a
text language (`text`, `json`, `yaml`: shown, never run). The HTML comment on the line
before a block may say
- `<!-- not run: REASON -->`: the block is shown only (the reason is required), or
- `<!-- run with: [exit=N] [mjvar.TOOL KEY=VALUE ...] ... -->`: run, with each named tool's
  keys replaced or added (a small budget where it trains: `mjvar.train es.max_steps=20000`),
  and with the exit status N expected instead of 0.
The site's pages run in nav order in one working folder, as a reader follows them (a later
tutorial uses the first one's run); the README runs in a folder of its own. Each folder
holds copies of the checkout's docs/, scripts/, conf/ and examples/, so no command writes into the
checkout."""
import os
import pathlib
import re
import shutil
import subprocess
import sys

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
RUN_LANGS = ("bash", "console", "python")
TEXT_LANGS = ("text", "json", "yaml")
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.S | re.M)
MARK = re.compile(r"<!-- (not run|run with):(.*?)-->\s*\Z", re.S)
SHOWN = {"reproduction.md": "REPRODUCTION.md"}   # site page -> the file it shows (scripts/docs_hooks.py)
TIMEOUT_S = 300


def nav_pages():
    """The site's pages in nav order (files relative to the root), then the README."""
    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]

    def walk(items):
        for item in items:
            value = list(item.values())[0] if isinstance(item, dict) else item
            if isinstance(value, list):
                yield from walk(value)
            else:
                yield SHOWN.get(value, f"docs/{value}")
    return list(walk(nav))


class Block:
    def __init__(self, page, line, lang, text, mark, arg):
        self.page, self.line, self.lang, self.text, self.mark, self.arg = page, line, lang, text, mark, arg

    def __repr__(self):
        return f"{self.page}:{self.line} ({self.lang})"


def blocks(page):
    """Every fenced block of `page`, with the marker on the line before it."""
    text = (ROOT / page).read_text(encoding="utf-8")
    out = []
    for m in FENCE.finditer(text):
        before = text[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mark = MARK.search(before + "\n")
        out.append(Block(page, text.count("\n", 0, m.start()) + 1, m.group(1).strip(), m.group(2),
                         mark.group(1) if mark else None, mark.group(2).strip() if mark else ""))
    return out


def run_with(arg):
    """`run with:`'s expected exit status and overrides per tool."""
    status, tools, tool = 0, {}, None
    for token in arg.split():
        if token.startswith("exit="):
            status = int(token[5:])
        elif token.startswith("mjvar."):
            tool = tools.setdefault(token, [])
        elif tool is None or "=" not in token:
            raise AssertionError(f"run with: {token!r} is not exit=N, a tool (mjvar.X) or one of its KEY=VALUE")
        else:
            tool.append(token)
    return status, tools


def with_overrides(script, tools):
    """`script` with each `python -m TOOL` command's keys replaced or added (continuation
    lines joined first; a trailing comment kept out of the command)."""
    lines = script.replace("\\\n", " ").splitlines()
    for i, line in enumerate(lines):
        for tool, overrides in tools.items():
            if not re.search(rf"python -m {re.escape(tool)}(\s|$)", line):
                continue
            command, hashed, comment = line.partition(" #")
            for kv in overrides:
                key = kv.split("=", 1)[0]
                pattern = rf"(?<=\s)[+~]*{re.escape(key)}=\S+"
                command = re.sub(pattern, kv, command) if re.search(pattern, command) else f"{command.rstrip()} {kv}"
            lines[i] = command + hashed + comment
    return "\n".join(lines) + "\n"


def environment():
    env = dict(os.environ)
    env["PATH"] = f"{pathlib.Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("MUJOCO_GL", "egl")
    return env


def sandbox(tmp):
    for name in ("docs", "scripts", "conf", "examples"):
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, tmp / name, ignore=shutil.ignore_patterns("parked", "__pycache__"))
    return tmp


def run_block(block, cwd, n):
    env = environment()
    if block.lang == "console":
        commands = re.split(r"^\$ ", block.text, flags=re.M)[1:]
        assert commands, f"{block}: a console block shows `$ command` lines"
        for part in commands:
            command, _, expected = part.partition("\n")
            got = subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True,
                                 timeout=TIMEOUT_S)
            assert got.returncode == 0, f"{block}: `{command}` exited {got.returncode}:\n{got.stderr[-3000:]}"
            assert got.stdout.rstrip() == expected.rstrip(), (
                f"{block}: `{command}` prints something else than the page shows:\n{got.stdout}")
        return
    status, tools = run_with(block.arg) if block.mark == "run with" else (0, {})
    if block.lang == "python":
        assert not tools, f"{block}: overrides are for commands, not Python"
        path = cwd / f"_snippet_{n}.py"
        path.write_text(block.text)
        argv = [sys.executable, path.name]
    else:
        argv = ["bash", "-e", "-c", with_overrides(block.text, tools)]
    got = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
    assert got.returncode == status, (f"{block} exited {got.returncode}, not {status}:\n"
                                      f"{got.stdout[-2000:]}\n{got.stderr[-3000:]}")


PAGES = nav_pages() + ["README.md"]


def test_every_block_is_run_or_says_why_not():
    assert len(PAGES) == len(set(PAGES)) and all((ROOT / p).is_file() for p in PAGES), PAGES
    bad = []
    for page in PAGES:
        for b in blocks(page):
            if b.lang not in RUN_LANGS + TEXT_LANGS:
                bad.append(f"{b}: a block's language must be one of {RUN_LANGS + TEXT_LANGS}")
            elif b.mark == "not run" and not b.arg:
                bad.append(f"{b}: `not run:` needs its reason")
            elif b.lang in TEXT_LANGS and b.mark == "run with":
                bad.append(f"{b}: a {b.lang} block is not run")
            elif b.mark == "run with":
                run_with(b.arg)   # its syntax
    assert not bad, "\n".join(bad)


def test_the_checker_finds_a_bare_block_and_applies_overrides(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("text\n\n```bash\nls\n```\n\n<!-- not run: why -->\n```python\nx\n```\n"
                    "<!-- run with: exit=2 mjvar.train es.max_steps=10 -->\n```bash\n"
                    "python -m mjvar.train es.max_steps=5000000 \\\n    task=ant  # c\n```\n")
    found = blocks(page)
    assert [(b.lang, b.mark, b.arg) for b in found] == [
        ("bash", None, ""), ("python", "not run", "why"),
        ("bash", "run with", "exit=2 mjvar.train es.max_steps=10")]
    status, tools = run_with(found[2].arg)
    assert status == 2 and with_overrides(found[2].text, tools) == (
        "python -m mjvar.train es.max_steps=10      task=ant  # c\n")
    assert with_overrides("python -m mjvar.train -m a=1\n", {"mjvar.train": ["b=2"]}) == \
        "python -m mjvar.train -m a=1 b=2\n"


@pytest.mark.slow
@pytest.mark.parametrize("group", ["site", "README.md"])
def test_the_pages_commands_and_snippets_run(group, tmp_path):
    cwd = sandbox(tmp_path)
    pages = [p for p in PAGES if p != "README.md"] if group == "site" else ["README.md"]
    n = 0
    for page in pages:
        for b in blocks(page):
            if b.lang in RUN_LANGS and b.mark != "not run":
                n += 1
                run_block(b, cwd, n)
    assert n >= (20 if group == "site" else 5), f"only {n} blocks ran"


def test_the_learning_table_is_the_committed_summary():
    """docs/guide/learning.md shows docs/learning/summary.md (scripts/learning.py's) as it is."""
    summary = (ROOT / "docs/learning/summary.md").read_text().strip()
    assert summary in (ROOT / "docs/guide/learning.md").read_text()


def test_every_training_key_is_in_the_configuration_reference():
    import dataclasses
    import typing
    from mjvar.config import TrainConfig

    def keys(cls, prefix=""):
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            if dataclasses.is_dataclass(hints[f.name]):
                yield from keys(hints[f.name], f"{prefix}{f.name}.")
            else:
                yield f"{prefix}{f.name}"
    page = (ROOT / "docs/reference/config.md").read_text() + (ROOT / "docs/guide/variations.md").read_text()
    missing = [k for k in keys(TrainConfig) if f"`{k}`" not in page]
    assert not missing, f"keys of the schema the reference does not list: {missing}"


def test_the_readme_is_a_front_door():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if "://" not in target:
            assert (ROOT / target).exists(), f"README links to {target}, which does not exist"
    assert "make test" in text and "make test" in (ROOT / ".ci/run").read_text()


def table_rows(page, first_cell):
    """The cells of the markdown table rows of `page` whose first cell is `first_cell`."""
    rows = []
    for line in (ROOT / page).read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] == first_cell:
            rows.append(cells)
    return rows


def test_the_performance_table_is_docs_bench_json():
    """Every number of docs/guide/performance.md's throughput table is docs/bench.json's
    (`python -m mjvar.bench`'s output), as it rounds them."""
    import json
    bench = json.loads((ROOT / "docs/bench.json").read_text())

    def spread(r, key, digits, unit=""):
        med, runs = r[key], r.get(f"{key}_runs")
        if runs is None or len(runs) == 1:
            return f"**{med:.{digits}f}{unit}**"
        return f"**{med:.{digits}f} ({min(runs):.{digits}f}–{max(runs):.{digits}f}){unit}**"
    from mjvar.tasks import ROBOTS
    labels = {name: name for name in ROBOTS}
    labels.update({f"{n}_evolved": f"{n}, evolved (5 M-step R-EA run, seed 0), 1 run" for n in ("hopper", "halfcheetah")})
    for key, label in labels.items():
        r = bench[key]
        expected = [label, str(r["pop_size"]), spread(r, "ratio_to_ceiling", 2), spread(r, "speedup_vs_dm_control", 1, "×"),
                    spread(r, "scaling_2_workers", 2, "×"), f"{r['steps_per_s']:,.0f}", f"{r['ceiling_steps_per_s']:,.0f}",
                    f"{r['dm_control_steps_per_s']:,.0f}", f"{r['peak_rss_mb']:.0f}", f"{r['physics_share']:.2f}",
                    f"{r['physics_bound_speedup_vs_dm_control']:.1f}×", f"{r['mean_episode_length']:.0f}"]
        rows = table_rows("docs/guide/performance.md", label)
        assert expected in rows, f"performance.md's row {label!r} is not docs/bench.json's: {rows} vs {expected}"


def test_the_fidelity_table_is_docs_fidelity_json():
    """The measured columns of docs/guide/robots.md's fidelity table are docs/fidelity.json's
    (`python -m mjvar.fidelity`'s output): episode length, R-RL return per step and floor
    displacement, ours and PyBullet's."""
    import json
    fid = json.loads((ROOT / "docs/fidelity.json").read_text())
    for robot, data in fid.items():
        rows = {r[1]: r for r in table_rows("docs/guide/robots.md", robot) if len(r) == 8}
        for protocol, p in data["protocols"].items():
            v = p["verdict"]
            row = rows[protocol]
            assert row[2].endswith(f"**{v['length'][0]:.1f}**") and row[3] == f"{v['length'][1]:.1f}", (robot, protocol, row)
            assert row[4].endswith(f"**{v['return_per_step'][0]:.2f}**") and row[5] == f"{v['return_per_step'][1]:.2f}", (robot, protocol, row)
            assert row[6] == f"{v['dx'][0]:.2f}" and row[7] == f"{v['dx'][1]:.2f}", (robot, protocol, row)


def test_the_core_hours_of_one_run_are_core_hours_py():
    """full-scale.md's cost of one run (the console block above it is run by the slow test)
    follows from scripts/cluster/core_hours.py's measured speeds."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("core_hours", ROOT / "scripts/cluster/core_hours.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    speeds, _ = module.speeds()
    hours = {t: s * module.BUDGET[t] / 1e6 / 3600 for t, (s, _) in speeds.items()}
    assert min(hours, key=hours.get) == "hopper" and max(hours, key=hours.get) == "humanoid"
    text = " ".join((ROOT / "docs/tutorials/full-scale.md").read_text().split())
    assert (f"One run is then {hours['hopper']:.1f} core-hours (Hopper, 50 M) to {hours['humanoid']:.1f} "
            f"(Humanoid, 100 M)") in text


def test_the_api_reference_documents_every_public_name():
    """docs/reference/api.md renders every name of `mjvar.__all__` (mkdocstrings' `::: module.name`,
    the very object `mjvar.name` is), and names every sub-package."""
    import importlib
    import types
    import mjvar
    page = (ROOT / "docs/reference/api.md").read_text()
    rendered = {}
    for path in re.findall(r"^::: ([\w.]+)$", page, re.M):
        module, _, name = path.rpartition(".")
        rendered.setdefault(name, []).append(getattr(importlib.import_module(module), name))
    missing = []
    for name in mjvar.__all__:
        obj = getattr(mjvar, name)
        if isinstance(obj, types.ModuleType):
            if f"`mjvar.{name}`" not in page:
                missing.append(name)
        elif name != "__version__" and not any(r is obj for r in rendered.get(name, ())):
            missing.append(name)
    assert not missing, f"names of mjvar.__all__ that api.md does not render: {missing}"


def test_the_scripts_print_what_the_pages_show(tmp_path):
    """The console blocks that show a script's output (`$ python scripts/...`: measured
    numbers derived from committed data, e.g. the core-hours of the full scale) are current,
    without the slow test's training: a new run in the data changes them."""
    cwd = sandbox(tmp_path)
    shown = [b for page in PAGES for b in blocks(page)
             if b.lang == "console" and b.mark != "not run" and b.text.startswith("$ python scripts/")]
    assert shown, "no page shows a script's output"
    for i, b in enumerate(shown):
        run_block(b, cwd, i)
