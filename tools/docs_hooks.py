"""MkDocs hooks of the documentation site (mkdocs.yml): the home page is the README, and each example named
in a page's ``<!-- run: examples/NAME.py -->`` marker is run as the site builds, its output put in the page."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def on_files(files, config):
    """The site's home page is the README, as it is (one text, not a copy kept beside it)."""
    from mkdocs.structure.files import File

    files.append(File.generated(config, "index.md", content=(ROOT / "README.md").read_text()))
    return files


def on_page_markdown(markdown, page, config, files):
    out = []
    for line in markdown.splitlines():
        out.append(line)
        text = line.strip()
        if text.startswith("<!-- run: ") and text.endswith("-->"):
            script = text[len("<!-- run: "):-3].strip()
            done = subprocess.run([sys.executable, str(ROOT / script)], cwd=ROOT, capture_output=True, text=True,
                                  timeout=600)
            if done.returncode != 0:  # the build fails, as a failed example must
                raise RuntimeError(f"{script} failed while the site was built:\n{done.stderr[-2000:]}")
            out += ["", f"Output of `python {script}`, run as this site was built:", "", "```text",
                    done.stdout.rstrip(), "```"]
    return "\n".join(out)
