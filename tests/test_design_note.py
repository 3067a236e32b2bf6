"""Every "DESIGN n" cited in the kit's tracked files resolves to section n of docs/design.md."""

import os
import re
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NOTE = os.path.join(ROOT, "docs", "design.md")
NUM_SECTIONS = 14
MIN_CITATIONS = 30  # the kit cites the note about 65 times; fewer means the scan went wrong

# "DESIGN 4", a range "DESIGN 3-4", a pair "DESIGN 4/7"; also "DESIGN.md section 5", "DESIGN.md sec. 2"
CITATION = re.compile(r"\bDESIGN(?:\.md)?\s+(?:section\s+|sec\.\s*)?(\d+)(?:([-/])(\d+))?")
HEADING = re.compile(r"^## (\d+)\. \S", re.MULTILINE)


def cited_sections(text):
    """The section numbers a text cites, in order: a range gives every number in it."""
    out = []
    for m in CITATION.finditer(text):
        first, sep, last = int(m.group(1)), m.group(2), m.group(3)
        if sep == "-":
            out += list(range(first, int(last) + 1))
        elif sep == "/":
            out += [first, int(last)]
        else:
            out.append(first)
    return out


def tracked_text_files():
    """(path relative to ROOT, text) of every tracked file that is text and not a .csv."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for rel in listed.decode().split("\0"):
        path = os.path.join(ROOT, rel)
        if not rel or rel.endswith(".csv") or not os.path.isfile(path):
            continue
        with open(path, "rb") as f:
            data = f.read()
        if b"\0" in data[:8192]:
            continue
        try:
            yield rel, data.decode("utf-8")
        except UnicodeDecodeError:
            continue


def citations():
    """Every citation as (file:line, section number)."""
    found = []
    for rel, text in tracked_text_files():
        for lineno, line in enumerate(text.splitlines(), start=1):
            found += [(f"{rel}:{lineno}", n) for n in cited_sections(line)]
    return found


def note_sections():
    with open(NOTE, encoding="utf-8") as f:
        return [int(n) for n in HEADING.findall(f.read())]


def test_every_design_citation_has_its_section():
    found = citations()
    assert len(found) >= MIN_CITATIONS, f"only {len(found)} DESIGN citations found in the tracked files"
    sections = set(note_sections())
    missing = [f"{where} cites DESIGN {n}" for where, n in found if n not in sections]
    assert not missing, "no such section in docs/design.md:\n" + "\n".join(missing)


def test_design_note_sections_are_numbered_in_order():
    assert note_sections() == list(range(1, NUM_SECTIONS + 1))
