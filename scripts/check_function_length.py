#!/usr/bin/env python3
"""Function lengths in C++ sources: every function body (free, member, or a lambda at
namespace scope; lambdas inside a function count toward it) from its signature's line to its
closing brace. Prints those longer than --max lines, longest first, and exits 1 when there is
one. Run by ctest as style.function_length over core/, fit/, server/ and cli/."""
import argparse
import pathlib
import re
import sys

CONTROL = re.compile(r"^\s*(if|for|while|switch|catch|else|do)\b")
SCOPE = re.compile(r"\b(namespace|class|struct|union|enum)\b[^()]*$")


def strip(text):
    """The text with comments, string and character literals blanked (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'R"([^(]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'" and not (c == "'" and i > 0 and text[i - 1].isalnum()):
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(c + re.sub(r"[^\n]", " ", text[i + 1:j - 1]) + c)
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    """(name, first line, last line) of each function body at namespace or class scope."""
    text = strip(path.read_text(encoding="utf-8"))
    stack, found, start = [], [], 0
    for i, c in enumerate(text):
        if c in ";{}":
            head = text[start:i]
            if c == "{":
                in_function = any(kind == "function" for kind, _, _ in stack)
                flat = " ".join(head.split())
                if in_function:
                    kind = "block"
                elif SCOPE.search(flat) or flat.startswith("extern") or "(" not in flat:
                    kind = "scope"
                elif CONTROL.match(flat):
                    kind = "block"
                else:
                    kind = "function"
                lead = len(head) - len(head.lstrip())
                first = text.count("\n", 0, start + lead) + 1
                name = re.findall(r"([~\w:]+)\s*\(", flat)
                stack.append((kind, first, name[0] if name else flat[:40]))
            elif c == "}" and stack:
                kind, first, name = stack.pop()
                if kind == "function" and not any(k == "function" for k, _, _ in stack):
                    found.append((name, first, text.count("\n", 0, i) + 1))
            start = i + 1
    return found


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("paths", nargs="+", help="folders or files")
    parser.add_argument("--max", type=int, default=150, help="the longest a function may be, in lines")
    parser.add_argument("--top", type=int, default=0, help="also list the N longest")
    args = parser.parse_args()
    rows = []
    for p in map(pathlib.Path, args.paths):
        files = [p] if p.is_file() else sorted(q for q in p.rglob("*") if q.suffix in (".cpp", ".h", ".cc"))
        for f in files:
            rows += [(last - first + 1, f"{f}:{first}", name) for name, first, last in functions(f)]
    rows.sort(reverse=True)
    for lines, where, name in rows[: args.top]:
        print(f"{lines:5d}  {where}  {name}")
    over = [r for r in rows if r[0] > args.max]
    for lines, where, name in over:
        print(f"too long: {where} {name}: {lines} lines (at most {args.max})")
    print(f"{len(rows)} functions, {len(over)} over {args.max} lines")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
