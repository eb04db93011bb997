"""mkdocs hook: tables generated from flapjax's registries at build time, so the pages cannot
drift from the code. A page asks for one with a marker line:

- `<!-- table: parameters -->`: `flapjax.params.REGISTRY` (name, units, range, model path);
- `<!-- table: outputs -->`: `flapjax.outputs.OUTPUTS` (name, units, options, description).
"""

from flapjax import outputs, params


def _cell(text) -> str:
    return str(text).replace("|", "\\|")


def _code(text) -> str:
    return f"`{text}`" if text else ""


def _parameters() -> str:
    rows = ["| name | units | range | model leaf | config key |", "|---|---|---|---|---|"]
    for name, p in params.REGISTRY.items():
        rows.append(f"| `{name}` | {_cell(p.units)} | {_cell(p.rule)} | {_code(p.path)} "
                    f"| {_code(p.config)} |")
    return "\n".join(rows)


def _option(key, default) -> str:
    return key if default is outputs.REQUIRED else f"{key}={default!r}"


def _outputs() -> str:
    rows = ["| name | units | options | description |", "|---|---|---|---|"]
    for name, o in outputs.OUTPUTS.items():
        options = ", ".join(_option(k, v) for k, v in o.options.items())
        rows.append(f"| `{name}` | {_cell(o.units)} | {_code(_cell(options))} "
                    f"| {_cell(o.description)} |")
    return "\n".join(rows)


TABLES = {"parameters": _parameters, "outputs": _outputs}


def on_page_markdown(markdown, page, config, files):
    for key, make in TABLES.items():
        marker = f"<!-- table: {key} -->"
        if marker in markdown:
            markdown = markdown.replace(marker, make())
    return markdown
