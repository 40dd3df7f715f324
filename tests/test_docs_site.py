"""The manual: `mkdocs build --strict` succeeds (a broken link, anchor, snippet or a page
left out of the nav fails it), every page of the nav exists, the README stays within
200 lines, and CI runs exactly the README's test command."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
README_MAX_LINES = 200


class _ConfigLoader(yaml.SafeLoader):
    """YAML loader for mkdocs.yml that reads MkDocs' own tags (``!relative``) as null."""


_ConfigLoader.add_multi_constructor("!", lambda loader, suffix, node: None)


def nav_pages(nav: object) -> list[str]:
    """Every Markdown file named in an mkdocs ``nav`` (nested lists and mappings)."""
    if isinstance(nav, str):
        return [nav] if nav.endswith(".md") else []
    if isinstance(nav, dict):
        return [page for value in nav.values() for page in nav_pages(value)]
    if isinstance(nav, list):
        return [page for entry in nav for page in nav_pages(entry)]
    return []


def test_readme_is_at_most_200_lines():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines"


def test_ci_runs_exactly_the_readmes_test_command():
    readme = (ROOT / "README.md").read_text()
    commands = readme.split("## Two commands for a new machine", 1)[1]
    blocks = re.findall(r"```bash\n(.*?)\n```", commands, re.S)
    assert len(blocks) >= 2
    test_command = blocks[1].strip()
    assert test_command.endswith("pytest -q")
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_command in [line.strip() for line in ci]


def test_every_page_of_the_nav_exists():
    config = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=_ConfigLoader)
    pages = nav_pages(config["nav"])
    assert "index.md" in pages and len(pages) >= 15
    docs_dir = ROOT / config.get("docs_dir", "docs")
    missing = [page for page in pages if not (docs_dir / page).is_file()]
    assert not missing, missing


def test_site_builds_strictly(tmp_path):
    site = tmp_path / "site"
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
         str(ROOT / "mkdocs.yml"), "--site-dir", str(site)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=170)
    assert result.returncode == 0, result.stdout + result.stderr
    assert (site / "index.html").is_file()
    assert (site / "vehicle" / "parameters" / "index.html").is_file()
