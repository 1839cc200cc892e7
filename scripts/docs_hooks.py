"""MkDocs hooks of the documentation site (mkdocs.yml `hooks:`).

- `docs/reproduction.md` shows the repository's REPRODUCTION.md, which lives at the root
  (where GitHub shows it) and links its figures as `docs/...`: the page's markdown is that
  file, its links made relative to docs/.
- `<!-- keys: MODULE:CLASS -->` in a page becomes the table of that tool's keys, made from
  its schema (mjvar.settings: each key's help line, rule and default, as `--help` prints
  them), so the reference cannot drift from the command line.
- The docstrings' Sphinx roles (`:class:` before a name in backticks) are dropped from the
  API pages' HTML, leaving the name as code.
Nothing else is rewritten: every other line of a page is what its file says."""
import dataclasses
import importlib
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
INCLUDED = {"reproduction.md": "REPRODUCTION.md"}   # site page -> file at the root it shows
KEYS = re.compile(r"^<!-- keys: ([\w.]+):(\w+) -->$", re.M)
ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc):(?=<code>)")


def keys_table(module: str, name: str) -> str:
    """The markdown table of the keys of the tool schema `module.name`."""
    from mjvar import settings
    schema = getattr(importlib.import_module(module), name)
    rows = ["| key | default | allowed | meaning |", "|---|---|---|---|"]
    for key, field in settings.fields_of(schema).items():
        cells = (f"`{key}`", f"`{settings._default_text(field)}`", settings.rule_of(schema, key),
                 settings.help_of(field))
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows)


def on_page_markdown(markdown, page, config, files):
    source = INCLUDED.get(page.file.src_uri)
    if source is not None:
        return (ROOT / source).read_text(encoding="utf-8").replace("](docs/", "](")
    return KEYS.sub(lambda m: keys_table(m.group(1), m.group(2)), markdown)


def on_page_content(html, page, config, files):
    return ROLE.sub("", html)
