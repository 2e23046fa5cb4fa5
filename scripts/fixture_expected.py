"""The bad-file corpus's `tests/data/bad/expected.txt` (one `NAME KIND` line per broken file, `#`
comments first), shared by the fixture scripts that add broken files to it."""


def update_expected(path, expect):
    """Rewrites `path` with its comment header, its entries and `expect`'s (name -> kind), those
    of `expect` replacing any of the same name, sorted by name."""
    lines = path.read_text().splitlines()
    header = [l for l in lines if l.startswith("#")]
    entries = {}
    for l in lines:
        if l.startswith("#") or not l.strip():
            continue
        name, kind = l.split(" ", 1)
        entries[name] = kind
    entries.update(expect)
    path.write_text("\n".join(header + [f"{k} {v}" for k, v in sorted(entries.items())]) + "\n")
