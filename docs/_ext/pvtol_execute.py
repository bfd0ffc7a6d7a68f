"""A Sphinx directive that runs a page's Python code when the site is built and shows what it printed.

```{execute}
:show: overview.png
from pvtol_sym import Params
print(Params().hover_thrust)
```

The blocks of one page share a namespace and run in order, in a fresh working folder (so relative paths
in the code land there, not in the source tree). The page shows each block's code, then what it printed,
then the PNG files named by ``:show:`` (embedded, so the page needs no extra files). An exception stops the
build with the block's traceback: a page built with this directive ran, from top to bottom, on the code
being documented. Pages that use it are read again on every build, so their output is never stale.
"""

from __future__ import annotations

import base64
import contextlib
import io
import os
import shutil
import time
import traceback
from pathlib import Path
from typing import Any, ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)


class ExecuteDirective(SphinxDirective):
    has_content = True
    option_spec: ClassVar[dict[str, Any]] = {"show": directives.unchanged, "alt": directives.unchanged}

    def run(self) -> list[nodes.Node]:
        env = self.env
        state = env.temp_data.setdefault("pvtol_execute", {})  # per page, dropped once the page is read
        if not state:
            state["ns"] = {"__name__": "__main__"}
            # A fresh folder per page and build, beside the doctrees (never in the source tree).
            cwd = Path(env.doctreedir) / "execute" / env.docname
            shutil.rmtree(cwd, ignore_errors=True)
            cwd.mkdir(parents=True)
            state["cwd"] = str(cwd)
            state["n"] = 0
        env.pvtol_execute_docs.add(env.docname)  # type: ignore[attr-defined]
        state["n"] += 1
        code = "\n".join(self.content)
        out = io.StringIO()
        old = os.getcwd()
        t0 = time.perf_counter()
        try:
            os.chdir(state["cwd"])
            with contextlib.redirect_stdout(out):
                exec(compile(code, f"<{env.docname} block {state['n']}>", "exec"), state["ns"])
        except Exception:
            msg = f"block {state['n']} of {env.docname} raised:\n{traceback.format_exc()}"
            raise self.error(msg) from None
        finally:
            os.chdir(old)
        logger.info(f"executed {env.docname} block {state['n']} in {time.perf_counter() - t0:.2f} s")
        result: list[nodes.Node] = []
        src = nodes.literal_block(code, code, language="python", classes=["executed-code"])
        result.append(src)
        printed = out.getvalue().rstrip("\n")
        if printed:
            result.append(nodes.literal_block(printed, printed, language="text", classes=["executed-output"]))
        for name in (self.options.get("show") or "").split():
            path = Path(state["cwd"]) / name
            if not path.is_file():
                raise self.error(f"block {state['n']} of {env.docname}: :show: {name} was not written")
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            alt = self.options.get("alt", name)
            result.append(nodes.image(uri=f"data:image/png;base64,{data}", alt=alt, classes=["executed-figure"]))
        return result


def _init_env(app: Sphinx, env: Any, docnames: list[str]) -> None:
    if not hasattr(env, "pvtol_execute_docs"):
        env.pvtol_execute_docs = set()


def _always_reread(app: Sphinx, env: Any, added: set[str], changed: set[str], removed: set[str]) -> list[str]:
    return sorted(d for d in getattr(env, "pvtol_execute_docs", set()) if d in env.found_docs)


def _purge(app: Sphinx, env: Any, docname: str) -> None:
    getattr(env, "pvtol_execute_docs", set()).discard(docname)


def _merge(app: Sphinx, env: Any, docnames: set[str], other: Any) -> None:
    env.pvtol_execute_docs |= getattr(other, "pvtol_execute_docs", set()) & docnames


def setup(app: Sphinx) -> dict[str, object]:
    app.add_directive("execute", ExecuteDirective)
    app.connect("env-before-read-docs", _init_env)
    app.connect("env-get-outdated", _always_reread)
    app.connect("env-purge-doc", _purge)
    app.connect("env-merge-info", _merge)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True, "env_version": 1}
