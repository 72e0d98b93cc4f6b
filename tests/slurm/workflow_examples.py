#!/usr/bin/env python3
"""The workflow examples of docs/cluster.md (docs/examples/workflows/), for the tests.

  workflow_examples.py docs CLUSTER_MD DIR
      every file of DIR appears in CLUSTER_MD, whole and word for word, as a fenced block
      (the page shows the files the tests run, not a copy that drifts); exit 1 naming one
      that does not.
  workflow_examples.py nextflow-script NF_FILE PROCESS NAME=VALUE...
      the bash script that Nextflow runs for one task of PROCESS: its script block, a Groovy
      GString, interpolated with the values given for ${NAME} / $NAME (a backslash before a
      newline joins the lines, \\$ is a dollar sign), as Nextflow would. Nextflow is not in
      Debian 12; this lets a test run what the process runs. Exit 1 when the block is not
      found or names a variable that has no value.
"""
import re
import sys
from pathlib import Path


def check_docs(page: Path, folder: Path) -> int:
    text = page.read_text()
    blocks = re.findall(r"^```[a-z]*\n(.*?)^```$", text, re.S | re.M)
    files = sorted(p for p in folder.iterdir() if p.is_file())
    if not files:
        print(f"{folder}: no example files")
        return 1
    for f in files:
        if f.read_text() not in blocks:
            print(f"{page}: no fenced block is {f} word for word")
            return 1
    print(f"{page}: shows {', '.join(f.name for f in files)} word for word")
    return 0


def nextflow_script(nf: Path, process: str, values: dict) -> int:
    text = nf.read_text()
    m = re.search(r"^process\s+" + re.escape(process) + r"\s*\{(.*?)^\}", text, re.S | re.M)
    if not m:
        print(f"{nf}: no process {process}", file=sys.stderr)
        return 1
    s = re.search(r"^\s*script:\s*\n\s*\"\"\"\n(.*?)\"\"\"", m.group(1), re.S | re.M)
    if not s:
        print(f'{nf}: process {process} has no script: """...""" block', file=sys.stderr)
        return 1
    body = s.group(1).replace("\\\n", "")  # Groovy: backslash-newline joins the lines
    out, i = [], 0
    while i < len(body):
        c = body[i]
        if c == "\\" and body.startswith("\\$", i):
            out.append("$")
            i += 2
        elif c == "$":
            v = re.match(r"\$\{([A-Za-z_][\w.]*)\}|\$([A-Za-z_]\w*)", body[i:])
            if not v:
                print(f"{nf}: a $ that Groovy would refuse at {body[i:i + 20]!r}", file=sys.stderr)
                return 1
            name = v.group(1) or v.group(2)
            if name not in values:
                print(f"{nf}: the script uses ${{{name}}}, which the test gives no value",
                      file=sys.stderr)
                return 1
            out.append(values[name])
            i += v.end()
        else:
            out.append(c)
            i += 1
    sys.stdout.write("".join(out))
    return 0


def main(argv):
    if len(argv) == 4 and argv[1] == "docs":
        return check_docs(Path(argv[2]), Path(argv[3]))
    if len(argv) >= 4 and argv[1] == "nextflow-script":
        values = dict(a.split("=", 1) for a in argv[4:])
        return nextflow_script(Path(argv[2]), argv[3], values)
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
