"""Every relative link and #anchor of README.md and docs/*.md resolves (scripts/check_docs_links.py),
and the checker catches each kind of broken link."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("check_docs_links", ROOT / "scripts" / "check_docs_links.py")
links = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(links)


def test_every_link_of_the_readme_and_docs_resolves():
    assert links.check(ROOT) == []


def test_the_readme_is_read_in_five_minutes():
    """Issue 31: the README stays under 250 lines; the rest lives in docs/."""
    assert len((ROOT / "README.md").read_text(encoding="utf-8").splitlines()) <= 250


@pytest.mark.parametrize("heading, anchor", [
    ("Quick start", "quick-start"),
    ("Chapter 3–4 results", "chapter-34-results"),                 # the en dash is punctuation
    ("`tsquad launch`: the node graph", "tsquad-launch-the-node-graph"),
    ("Faults: nodes and vehicles that die (and come back)", "faults-nodes-and-vehicles-that-die-and-come-back"),
    ("§5 The leader–follower formation (eq. 5.1–5.28)", "5-the-leaderfollower-formation-eq-51528"),
    ("Wind, uncertainty & baselines", "wind-uncertainty--baselines"),
    ("The [runtime](runtime.md) page", "the-runtime-page"),
    ("fleet_kernel and real_time", "fleet_kernel-and-real_time"),
])
def test_slugs_follow_githubs_rules(heading, anchor):
    assert links.slug(heading) == anchor


@pytest.fixture()
def tree(tmp_path):
    """A small repository: a README and two docs pages that link each other correctly."""
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    (tmp_path / "docs" / "figures" / "x.png").write_bytes(b"\x89PNG")
    (tmp_path / "README.md").write_text(
        "# tsquad\n\n## Quick start\n\n![x](docs/figures/x.png) [guide](docs/guide.md#the-node-graph), "
        "[top](#quick-start), [site](https://example.org/a#b), `[not a link](nowhere.md)`\n\n"
        "```\n[in a code block](nowhere.md)\n```\n")
    (tmp_path / "docs" / "guide.md").write_text(
        "# Guide\n\n## The node graph\n\n## Notes\n\n## Notes\n\n[back](../README.md#quick-start) "
        "[second notes](#notes-1) [folder](figures/)\n")
    return tmp_path


def test_a_correct_tree_passes(tree):
    assert links.check(tree) == []


@pytest.mark.parametrize("page, text, expect", [
    ("README.md", "[gone](docs/missing.md)", "no file docs/missing.md"),
    ("README.md", "[bad anchor](docs/guide.md#the-graph)", "no heading with anchor #the-graph in docs/guide.md"),
    ("docs/guide.md", "[own anchor](#nodes)", "no heading with anchor #nodes"),
    ("docs/guide.md", "[third notes](#notes-2)", "no heading with anchor #notes-2"),
    ("docs/guide.md", "![fig](figures/y.png)", "no file docs/figures/y.png"),
    ("docs/guide.md", "[shared](../../shared/ros2-jazzy/setup.sh)", "leaves the repository"),
    ("README.md", "[abs](/docs/guide.md)", "absolute link"),
    ("README.md", "see /work/shared/ros2-jazzy", "names a /work/ path"),
    ("README.md", "[png anchor](docs/figures/x.png#top)", "not Markdown"),
])
def test_a_broken_link_is_reported(tree, page, text, expect):
    f = tree / page
    f.write_text(f.read_text() + "\n" + text + "\n")
    problems = links.check(tree)
    assert len(problems) == 1 and expect in problems[0] and problems[0].startswith(page + ":"), problems
    # and the command fails, as CI needs
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "check_docs_links.py"), str(tree)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and expect in r.stdout
