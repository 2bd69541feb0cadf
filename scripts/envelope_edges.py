"""The edges table of an envelope (`quadcpg experiment envelope --json`), as the book's pages
print it: one row per family, a 90% and a 50% column per table. Imported by scripts/envelope.sh
and scripts/adaptive.sh."""


def tables_and_families(v):
    """The tables and the families of envelope `v`, each in the order the curves name them."""
    tables, fams = [], []
    for c in v["curves"]:
        if c["table"] not in tables:
            tables.append(c["table"])
        if c["family"] not in fams:
            fams.append(c["family"])
    return tables, fams


def edge(e, brackets=True):
    """One edge: `≥ x (limit)` holding to the family's limit, `≥ x` to a fixed grid's end, `< x`
    failing at its mildest point, else value [interval] and, with `brackets`, the grid points
    around it (a–b)."""
    b = e.get("beyond")
    if b == "limit":
        return f"≥ {e['value']:g} (limit)"
    if b == "most-severe":
        return f"≥ {e['value']:g}"
    if b == "mildest":
        return f"< {e['value']:g}"
    text = f"{e['value']:.2f} [{e['interval'][0]:.2f}, {e['interval'][1]:.2f}]"
    if brackets:
        text += f" ({e['bracket'][0]:.3g}–{e['bracket'][1]:.3g})"
    return text


def print_edges(v, brackets=True):
    """Prints the edges table of envelope `v` (Markdown)."""
    tables, fams = tables_and_families(v)
    by = {(c["table"], c["family"]): c for c in v["curves"]}
    print("| family | unit | " + " | ".join(f"{t}: 90% | {t}: 50%" for t in tables) + " |")
    print("|---|---|" + "---|---|" * len(tables))
    for f in fams:
        unit = by[(tables[0], f)]["unit"]
        cells = [f"{edge(by[(t, f)]['edge90'], brackets)} | {edge(by[(t, f)]['edge50'], brackets)}"
                 for t in tables]
        print(f"| {f} | {unit} | " + " | ".join(cells) + " |")
