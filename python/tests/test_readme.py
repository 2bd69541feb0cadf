"""The Python examples that the README and the package's README show run as written (issue 25):
each ```python block, executed from the repository's root, with its tiny batches."""

import contextlib
import io
import os
import re

import pytest

from conftest import REPO

PAGES = [REPO / "README.md", REPO / "python" / "README.md"]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def _blocks(page):
    return BLOCK.findall(page.read_text())


def test_the_readmes_have_python_examples():
    assert all(_blocks(p) for p in PAGES), "each README shows a Python example"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_the_readme_python_example_runs_as_written(page):
    old = os.getcwd()
    os.chdir(REPO)
    try:
        for i, code in enumerate(_blocks(page)):
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                exec(compile(code, f"{page.name}:python block {i}", "exec"), {})
            # Every example prints what it shows; an empty output would mean it printed nothing.
            assert out.getvalue().strip(), f"{page.name}: python block {i} printed nothing"
    finally:
        os.chdir(old)
