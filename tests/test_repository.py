"""The repository as a reader meets it: every documented command runs, the imports form no
circle, and the tree speaks of the kit, not of how it was made."""

import ast
import os
import re
import runpy
import shlex
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = ("README.md", "RESULTS.md", "docs/earlier-configs.md")


def tracked_files():
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [f for f in out.splitlines() if os.path.exists(os.path.join(ROOT, f))]


def doc_text(name):
    """A tracked text file's contents (utf-8)."""
    with open(os.path.join(ROOT, name), encoding="utf-8") as f:
        return f.read()


# ----------------------------------------------------------------- documented commands
def documented_commands(doc):
    """Every line of a fenced code block in ``doc`` that is a ``python ...`` command."""
    blocks = re.findall(r"^```[^\n]*\n(.*?)^```", doc_text(doc), flags=re.M | re.S)
    return [line.strip() for block in blocks for line in block.splitlines() if line.strip().startswith("python ")]


def command_key(argv):
    """What a command's --help belongs to: the script (and the harlac.py subcommand), or the module."""
    if argv[1] == "-m":
        return tuple(argv[1:3])
    return tuple(argv[1:3]) if argv[1] == "harlac.py" else (argv[1],)


def helptext(key, capsys):
    """(exit status, output) of ``python <key> --help`` from the repository root. The kit's own
    entry points (``harlac.py`` and its subcommands, ``-m experiments.<name>``, the bench
    scripts) run in this process as ``__main__`` (``runpy``), the import cost paid once;
    anything else (``-m pytest``) in a subprocess."""
    argv0 = " ".join(key)
    if key[0] == "harlac.py":
        target = lambda: runpy.run_path(os.path.join(ROOT, "harlac.py"), run_name="__main__")  # noqa: E731
    elif key[0] == "-m" and key[1].startswith("experiments."):
        target = lambda: runpy.run_module(key[1], run_name="__main__", alter_sys=True)  # noqa: E731
    elif key[0].startswith("bench/"):
        target = lambda: runpy.run_path(os.path.join(ROOT, key[0]), run_name="__main__")  # noqa: E731
    else:
        done = subprocess.run([sys.executable, *key, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120)
        return done.returncode, done.stdout + done.stderr
    saved_argv, saved_cwd = sys.argv, os.getcwd()
    sys.argv = [argv0 if key[0] == "-m" else key[0], *key[1:], "--help"]
    os.chdir(ROOT)
    try:
        target()
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        sys.argv = saved_argv
        os.chdir(saved_cwd)
    out = capsys.readouterr()
    return code, out.out + out.err


def test_every_documented_command_answers_help_and_knows_its_flags(capsys):
    """Each ``python ...`` line in the docs' code blocks runs with --help (exit 0, from the
    repository root), and every --flag it uses is one that --help lists."""
    commands = [shlex.split(c) for doc in DOCS for c in documented_commands(doc)]
    assert len(commands) >= 20, "the docs should show the kit's commands"
    helps = {key: helptext(key, capsys) for key in sorted({command_key(argv) for argv in commands})}
    for argv in commands:
        code, text = helps[command_key(argv)]
        assert code == 0, f"`{shlex.join(argv)} --help` exited with {code}: {text[-300:]}"
        for flag in (a.split("=")[0] for a in argv[2:] if a.startswith("--")):
            assert re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", text), \
                f"`{shlex.join(argv)}`: {flag} is not a flag of {' '.join(command_key(argv))}"


def test_the_command_line_answers_help_in_a_fresh_process():
    """`python harlac.py --help` from the repository root, in its own process, as a user runs it."""
    done = subprocess.run([sys.executable, "harlac.py", "--help"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "train" in done.stdout and "reproduce" in done.stdout, done.stderr[-300:]


def test_help_and_flag_errors_load_neither_torch_nor_pybullet_nor_matplotlib():
    """`--help` of the command line and of every subcommand, and a misused flag, import none of
    the heavy modules: they are imported inside the subcommand that needs them."""
    probe = ("import sys\n"
             "import harlac\n"
             "for argv in ([], ['--help'], ['train', '--help'], ['eval', '--help'], ['sweep', '--help'],\n"
             "             ['play', '--help'], ['figures', '--help'], ['attack', '--help'], ['reproduce', '--help'],\n"
             "             ['train', '--num-envs', '0'],\n"
             "             ['eval', 'x', '--sea-states', '6'], ['sweep', 'x', '--sigma', '-1']):\n"
             "    try:\n"
             "        harlac.main(argv)\n"
             "    except SystemExit:\n"
             "        pass\n"
             "print(sorted(m for m in ('torch', 'pybullet', 'matplotlib') if m in sys.modules))\n")
    done = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-300:]
    assert done.stdout.strip().splitlines()[-1] == "[]"


# ----------------------------------------------------------------- links
def anchors(path):
    """The anchors GitHub gives the headings of a markdown file: lower case, punctuation
    dropped, spaces as hyphens, a repeated heading numbered -1, -2, ..."""
    seen, out = {}, set()
    in_code = False
    for line in open(path, encoding="utf-8"):
        if line.startswith("```"):
            in_code = not in_code
        m = None if in_code else re.match(r"#{1,6} +(.*?) *$", line)
        if m:
            slug = re.sub(r"[^\w\- ]", "", m.group(1).lower()).replace(" ", "-")
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def test_every_link_between_the_docs_resolves():
    """Each relative link of a tracked markdown file names a file of the tree and, with a
    #fragment, a heading of that file."""
    broken = []
    for doc in (f for f in tracked_files() if f.endswith(".md")):
        text = doc_text(doc)
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):
                continue  # a web address
            path, _, fragment = target.partition("#")
            full = os.path.normpath(os.path.join(ROOT, os.path.dirname(doc), path)) if path else os.path.join(ROOT, doc)
            if not os.path.exists(full):
                broken.append(f"{doc}: {target} (no such file)")
            elif fragment and full.endswith(".md") and fragment not in anchors(full):
                broken.append(f"{doc}: {target} (no such heading)")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_the_guide_and_the_report_keep_their_length():
    """The README is a guide of at most 400 lines and RESULTS.md a report of at most 450 that
    opens with a verdict of at most 20 lines: what grows past that moves beside its data."""
    readme, results = doc_text("README.md").splitlines(), doc_text("RESULTS.md")
    assert len(readme) <= 400, f"README.md has {len(readme)} lines"
    assert len(results.splitlines()) <= 450, f"RESULTS.md has {len(results.splitlines())} lines"
    verdict = results.split("\n## Verdict\n", 1)[1].split("\n## ", 1)[0].strip().splitlines()
    assert len(verdict) <= 20, f"the verdict has {len(verdict)} lines"
    assert results.index("## Verdict") < results.index("## How to read these numbers")


# ----------------------------------------------------------------- imports
def local_modules():
    """Module name -> path of every Python module of the kit (tests aside)."""
    mods = {}
    for f in tracked_files():
        if not f.endswith(".py") or f.startswith(("tests/", "bench/")):
            continue
        name = f[:-3].replace("/", ".").removesuffix(".__init__")
        mods[name] = os.path.join(ROOT, f)
    return mods


def imports_of(path, mods):
    """The kit's modules that ``path`` imports anywhere in it (function-local imports too)."""
    found = set()
    for node in ast.walk(ast.parse(open(path).read())):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        for n in names:
            for candidate in (n, n + ".__main__"):
                if candidate in mods:
                    found.add(candidate)
    return found


def test_the_imports_form_no_circle_and_harlac_is_on_top():
    """Dependencies point one way: no module imports, directly or through others, a module
    that imports it back, and nothing imports the command line."""
    mods = local_modules()
    assert {"harlac", "train", "runs", "config", "catch_env", "happo"} <= set(mods)
    graph = {m: imports_of(p, mods) - {m} for m, p in mods.items()}
    assert not [m for m, deps in graph.items() if "harlac" in deps], "nothing may import harlac.py"
    done, order = set(), []

    def visit(m, path):
        assert m not in path, "import circle: " + " -> ".join(path[path.index(m):] + [m])
        if m in done:
            return
        for d in sorted(graph[m]):
            visit(d, path + [m])
        done.add(m)
        order.append(m)

    for m in sorted(graph):
        visit(m, [])
    assert order.index("constants") < order.index("catch_env") < order.index("train") < order.index("harlac")


# ----------------------------------------------------------------- words
DIARY = re.compile("sess" + r"ion|issue\s*#?\s*[0-9]", re.I)  # spelled apart so this file passes


def test_the_tree_speaks_of_the_kit_not_of_how_it_was_made():
    """No tracked file or file name speaks of the development process."""
    files = tracked_files()
    assert len(files) > 100
    assert not [f for f in files if DIARY.search(f)]
    hits = []
    for f in files:
        try:
            text = doc_text(f)
        except (UnicodeDecodeError, IsADirectoryError):
            continue  # a binary file: a PNG, a GIF, a checkpoint
        hits += [f"{f}:{k + 1}" for k, line in enumerate(text.splitlines()) if DIARY.search(line)]
    assert not hits, "the tree speaks of how it was made: " + ", ".join(hits[:10])
