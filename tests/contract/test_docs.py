"""The documentation stands alone and holds together: the API reference builds, nothing
refers to files outside the repository, every "THEORY.md section N" exists, and every
relative Markdown link of the README and docs/ resolves."""

import re
import subprocess

import pytest
from helpers.repo_scripts import ROOT, load_script

THEORY = ROOT / "docs" / "THEORY.md"
#: The numbered sections of docs/THEORY.md; code and documents cite them by number.
SECTIONS = range(1, 16)

# Split so that this file does not match its own patterns.
FORBIDDEN = ("../" + "shared", "SPEC" + ".md", "SPEC" + " section", "DRAKE" + "_NOTES")

# "THEORY.md section 8 b", "THEORY.md sections 4, 9", "THEORY.md sections 1-5",
# "[docs/THEORY.md](docs/THEORY.md) section 8", "THEORY.md section 4.10".
CITATION = re.compile(
    r"THEORY\.md(?:`|\]\([^)]*\)|\))*,?\s+sections?\s+"
    r"(\d+(?:\.\d+)?(?:\s*(?:-|–|,|and)\s*\d+(?:\.\d+)?)*)"
)
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def tracked_text_files():
    """(path, text) of every file git tracks, except binary ones and this file."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=30
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout (git ls-files failed)")
    files = []
    for name in out.decode().split("\0"):
        path = ROOT / name
        if not name or not path.is_file() or path.name == "test_docs.py":
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue
        files.append((name, data.decode("utf-8", errors="replace")))
    assert files, "git lists no files"
    return files


def cited_sections(spec):
    """The section numbers of one citation, e.g. "1-5" -> [1, 2, 3, 4, 5], "4, 9" -> [4, 9],
    "4.10" -> [4]."""
    numbers = []
    for part in re.split(r"\s*(?:,|and)\s*", spec):
        ends = [int(float(x)) for x in re.split(r"\s*[-–]\s*", part) if x]
        numbers += list(range(ends[0], ends[-1] + 1)) if len(ends) == 2 else ends
    return numbers


def test_citation_parser():
    assert cited_sections("8") == [8]
    assert cited_sections("1-5") == [1, 2, 3, 4, 5]
    assert cited_sections("4, 9") == [4, 9]
    assert cited_sections("4.10") == [4]
    text = "see THEORY.md sections 2-3 and [docs/THEORY.md](docs/THEORY.md) section 14"
    assert [m.group(1) for m in CITATION.finditer(text)] == ["2-3", "14"]


def test_api_reference_builds(tmp_path):
    pytest.importorskip("pdoc", reason='the API reference needs pip install ".[docs]"')
    make_api = load_script("docs/make_api.py")
    modules = make_api.build(tmp_path)
    assert "afsnc_drake.systems.controllers" in modules and "afsnc_drake.__main__" not in modules
    expected = {
        "afsnc_drake": ["AfsncController", "simulate", "load_scenario", "ConfigError"],
        "afsnc_drake/systems/controllers": [
            "SmcController",
            "NnsmcController",
            "NnsmacController",
            "AfsncController",
            "SlidingModeControllerBase",
        ],
        "afsnc_drake/loop/assembly": ["add_closed_loop", "build_closed_loop"],
        "afsnc_drake/loop/simulation": ["run_loop", "simulate", "SimulationResult"],
        "afsnc_drake/config/scenario": ["Scenario", "load_scenario"],
        "afsnc_drake/config/params": ["ControllerParams"],
        "afsnc_drake/errors": ["ConfigError", "SimulationDiverged"],
        "afsnc_drake/core/metrics": ["compute_metrics"],
    }
    for page, names in expected.items():
        html = (tmp_path / f"{page}.html").read_text()
        for name in names:
            assert f'id="{name}"' in html, f"{name} missing from {page}.html"
    # Google-style "Args:" sections are rendered as argument lists.
    assert "Arguments:" in (tmp_path / "afsnc_drake/systems/controllers.html").read_text()
    assert (tmp_path / "index.html").is_file()


def test_nothing_refers_outside_the_repository():
    bad = [
        f"{name}:{lineno}: {line.strip()}"
        for name, text in tracked_text_files()
        for lineno, line in enumerate(text.splitlines(), 1)
        if any(word.lower() in line.lower() for word in FORBIDDEN)
    ]
    assert not bad, "references to files outside the repository:\n" + "\n".join(bad)


def test_theory_has_the_numbered_sections():
    headings = re.findall(r"^## (\d+)\. \S", THEORY.read_text(), flags=re.MULTILINE)
    assert [int(h) for h in headings] == list(SECTIONS)


def test_theory_scenario_example_loads(tmp_path):
    # The scenario YAML of THEORY.md section 9 is a valid scenario (its field names and
    # defaults follow the code).
    from afsnc_drake.config.scenario import load_scenario
    from afsnc_drake.model.resolve import validate_scenario

    block = re.search(r"```yaml\n(duration:.*?)```", THEORY.read_text(), flags=re.DOTALL)
    assert block, "THEORY.md section 9 has no scenario YAML block"
    path = tmp_path / "theory_example.yaml"
    path.write_text(block.group(1))
    validate_scenario(load_scenario(str(path)))


def test_every_theory_citation_exists():
    found, bad = 0, []
    for name, text in tracked_text_files() + [("docs/THEORY.md", THEORY.read_text())]:
        for lineno, line in enumerate(text.splitlines(), 1):
            for match in CITATION.finditer(line):
                found += 1
                if not set(cited_sections(match.group(1))) <= set(SECTIONS):
                    bad.append(f"{name}:{lineno}: {match.group(0)}")
    assert found > 20  # the pattern still finds the citations
    assert not bad, "citations of THEORY.md sections that do not exist:\n" + "\n".join(bad)


def test_relative_markdown_links_resolve():
    documents = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
    bad, checked = [], 0
    for doc in documents:
        for target in LINK.findall(doc.read_text()):
            if re.match(r"[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue  # a URL, or an anchor in the same page
            checked += 1
            path = (doc.parent / target.split("#")[0]).resolve()
            if not path.exists():
                bad.append(f"{doc.relative_to(ROOT)}: {target}")
    assert checked > 20
    assert not bad, "relative links to missing files:\n" + "\n".join(bad)
