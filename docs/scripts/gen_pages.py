"""Pages generated at build time (mkdocs-gen-files): the home page from the README's opening,
one API page per public module found in `python/flexarm` (plus the native module's stub), and
one gallery page per file in `examples/`.

Everything is derived from the tree, so moving a module, adding one or adding an example needs
no edit here or in `mkdocs.yml`. A module is public when no part of its dotted name starts with
an underscore; `flexarm._flexpy` is documented from its stub `_flexpy.pyi` because the Python
layer re-exports and wraps it.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import mkdocs_gen_files

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "python" / "flexarm"
EXAMPLES = ROOT / "examples"

# Private modules documented anyway, with the title of their page.
EXTRA_MODULES = {"flexarm._flexpy": "flexarm._flexpy (native module)"}


def fence(text: str, lang: str) -> str:
    """`text` in a code fence longer than any run of backticks inside it."""
    longest = max((len(m) for m in re.findall(r"`+", text)), default=0)
    ticks = "`" * max(3, longest + 1)
    return f"{ticks}{lang}\n{text.rstrip()}\n{ticks}\n"


# -- home page ---------------------------------------------------------------------------------


def home_page() -> None:
    readme = (ROOT / "README.md").read_text()
    opening = readme.split("\n## ", 1)[0].rstrip()
    with mkdocs_gen_files.open("index.md", "w") as page:
        page.write(opening + "\n\n")
        page.write((ROOT / "docs" / "scripts" / "home_tail.md").read_text())


# -- API reference -----------------------------------------------------------------------------


def public_modules() -> list[tuple[str, ...]]:
    """Dotted names (as tuples) of every public module and package under `python/flexarm`."""
    names = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts[-1] == "__main__" or any(p.startswith("_") for p in parts):
            continue
        names.append(parts)
    return names


def reference_pages() -> None:
    nav = mkdocs_gen_files.Nav()
    modules = [(parts, ".".join(parts)) for parts in public_modules()]
    modules += [(tuple(name.split(".")), title) for name, title in EXTRA_MODULES.items()]
    for parts, title in sorted(modules):
        name = ".".join(parts)
        doc_path = Path("reference", *parts, "index.md")
        nav[parts] = doc_path.relative_to("reference").as_posix()
        with mkdocs_gen_files.open(doc_path, "w") as page:
            page.write(f"# {title}\n\n::: {name}\n    options:\n      show_root_heading: false\n")
    with mkdocs_gen_files.open("reference/SUMMARY.md", "w") as summary:
        summary.writelines(nav.build_literate_nav())


# -- gallery -----------------------------------------------------------------------------------


def python_example(path: Path) -> tuple[str, str]:
    """Title and description of an example script: its module docstring."""
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    title, _, body = doc.partition("\n\n")
    return " ".join(title.split()) or path.name, body.strip()


def toml_example(path: Path) -> tuple[str, str]:
    """Title and description of an example spec: its leading comment block. Indented comment
    lines (commands, tables) stay preformatted."""
    comment = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        comment.append(line[2:] if line.startswith("# ") else line[1:])
    tomllib.loads(path.read_text())  # a broken example fails the build, not the reader
    blocks: list[tuple[bool, list[str]]] = []
    for line in comment:
        pre = line.startswith("  ")
        if blocks and blocks[-1][0] == pre:
            blocks[-1][1].append(line)
        else:
            blocks.append((pre, [line]))
    text = " ".join(s.strip() for pre, lines in blocks if not pre for s in lines)
    title = re.split(r"(?<=\.)\s", text, maxsplit=1)[0] if text else path.name
    parts = [fence("\n".join(lines), "text") if pre else " ".join(lines) for pre, lines in blocks]
    if parts and parts[0].startswith(title):  # the title is the first sentence: say it once
        parts[0] = parts[0][len(title) :].lstrip()
    return title.rstrip("."), "\n\n".join(p for p in parts if p)


def gallery_pages() -> None:
    examples = sorted(
        [p for p in EXAMPLES.iterdir() if p.suffix in (".py", ".toml")],
        key=lambda p: (p.suffix != ".py", p.name),
    )
    rows = []
    nav = ["* [Gallery](index.md)\n"]
    for path in examples:
        is_py = path.suffix == ".py"
        title, body = python_example(path) if is_py else toml_example(path)
        slug = f"{path.stem}{'' if is_py else '_spec'}"
        run = (
            f"python examples/{path.name} out.png"
            if is_py
            else f"flexarm rollout examples/{path.name} -o out/{path.stem}.npz "
            f"--plot out/{path.stem}.png"
        )
        with mkdocs_gen_files.open(f"gallery/{slug}.md", "w") as page:
            page.write(f"# {path.name}\n\n**{title}**\n\n{body}\n\n")
            page.write("## Run it\n\n" + fence(run, "sh") + "\n")
            page.write(f"## Source: `examples/{path.name}`\n\n")
            page.write(fence(path.read_text(), "python" if is_py else "toml"))
        kind = "script" if is_py else "study"
        rows.append(f"| [`{path.name}`]({slug}.md) | {kind} | {title.replace('|', '/')} |")
        nav.append(f"* [{path.name}]({slug}.md)\n")
    with mkdocs_gen_files.open("gallery/index.md", "w") as page:
        page.write(
            "# Gallery\n\n"
            "Every file in `examples/`: the scripts save a figure (`python examples/NAME.py "
            "out.png`), the TOML files are studies for the `flexarm` command (see the "
            "[command-line guide](../guide/cli.md)). Each page shows what the example "
            "demonstrates and its full source; the pages are generated from the files at "
            "build time.\n\n"
            "| example | kind | what it shows |\n|---|---|---|\n" + "\n".join(rows) + "\n"
        )
    with mkdocs_gen_files.open("gallery/SUMMARY.md", "w") as summary:
        summary.writelines(nav)


home_page()
reference_pages()
gallery_pages()
