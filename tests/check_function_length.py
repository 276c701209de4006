#!/usr/bin/env python3
"""Function lengths of libslface's C++ code, against the project's limit of about 80 lines.

A simple measure, not a parser: comments, string and character literals (raw strings too) and
preprocessor lines are blanked first; then braces are matched. A `{` at namespace, class or
`extern "C"` scope whose statement so far looks like a function header (it ends in `)`, maybe
followed by const, noexcept, override, final, `-> type`, or a constructor's initializer list)
opens a function; its length is the number of lines from the header's first line (template<...>
included) to the closing `}`. Lambdas and local classes count as part of their function.

    check_function_length.py [ROOT]        measures src/, exporters/, capi/, tools/ under ROOT
                                           (default: this file's repository)
    check_function_length.py --self-test   also proves that a 100-line function is reported
                                           (a scratch tree with one must fail)

It prints every function over the limit (file:line, name, lines; "allowed" when it is in
ALLOWED below) and the ten longest; a function over the limit that is not allowed is an error.
Exit status 0: clean; 1: a function over the limit that is not allowed; 2: usage.
"""
import bisect
import io
import os
import re
import shutil
import sys
import tempfile

LIMIT = 80
FOLDERS = ["src", "exporters", "capi", "tools"]
SUFFIXES = (".cpp", ".hpp", ".h", ".cc", ".c")

# Functions over the limit that are allowed for now: (file, function) -> its length when it was
# listed (measured on main at "0.2.0"). These are in files other people own or are reshaping
# right now (issue 10), not in the files of the "shape" branch; each entry goes when its
# function is split. An entry whose function is no longer over the limit is reported as stale
# (remove it); one that grew is reported too.
ALLOWED = {
    # the lead's (issue 10: the Track carries all analysis)
    ("exporters/plot/timeline.cpp", "make_layout"): 94,
    # the StateClassifier helper's (issue 10: train-states and eval-states become library calls)
    ("tools/cmd_states.cpp", "cmd_eval_states"): 84,
    # research harnesses and LEM stages, not reshaped yet
    ("src/research/pose_training.cpp", "evaluate_pose"): 102,
    ("src/research/landmark_eval.cpp", "evaluate_landmarks"): 93,
    ("src/ensemble/mouth.cpp", "mouth_points"): 104,
    ("src/features/facial_features.cpp", "compute_facial_features"): 95,
}

SCOPE_KEYWORD = re.compile(r"\b(namespace|class|struct|union|enum)\b")
EXTERN_C = re.compile(r'\bextern\s*"\s*"\s*$')  # extern "C" with the literal blanked
ACCESS = re.compile(r"^\s*(public|private|protected)\s*:(?!:)")
# What may follow a function's closing parenthesis before its body.
TAIL = re.compile(
    r"\)\s*(?:const\b|volatile\b|noexcept\b(?:\s*\([^()]*\))?|override\b|final\b|mutable\b|&&|&|try\b|"
    r"->\s*[\w:<>,\s\*&]+?|\s)*$"
)
CTOR_INIT = re.compile(r"\)\s*(?:noexcept\b(?:\s*\([^()]*\))?\s*)?:(?!:)")
CONTROL = re.compile(r"^\s*(if|for|while|switch|catch|do|else|return)\b")


def blank_code(text):
    """text with comments, literals and preprocessor lines replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    line_start = True
    while i < n:
        c = text[i]
        if line_start and c == "#":
            # A preprocessor line, with its continuations.
            while i < n and text[i] != "\n":
                if text[i] == "\\" and i + 1 < n and text[i + 1] == "\n":
                    out.append(" \n")
                    i += 2
                    continue
                out.append(" ")
                i += 1
            continue
        if c == "\n":
            out.append(c)
            line_start = True
            i += 1
            continue
        if c in " \t":
            out.append(c)
            i += 1
            continue
        line_start = False
        if text.startswith("//", i):
            while i < n and text[i] != "\n":
                out.append(" ")
                i += 1
            continue
        if text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            out.append(re.sub(r"[^\n]", " ", text[i:end]))
            i = end
            continue
        m = re.match(r'(?:u8|u|U|L)?R"([^()\\ \n]{0,16})\(', text[i:i + 24])
        if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            close = ")" + m.group(1) + '"'
            end = text.find(close, i + m.end())
            end = n if end < 0 else end + len(close)
            out.append('"' + re.sub(r"[^\n]", " ", text[i + 1:end - 1]) + '"')
            i = end
            continue
        if c == "'" and i > 0 and text[i - 1] in "0123456789abcdefABCDEF" and i + 1 < n and text[i + 1].isalnum():
            out.append(" ")  # a digit separator (1'000)
            i += 1
            continue
        if c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(c + " " * max(0, j - i - 2) + (c if j - i >= 2 else ""))
            i = j
            continue
        out.append(c)
        i += 1
    return "".join(out)


def function_name(head):
    """The name before the first top-level '(' of a header, e.g. "Foo::bar" or "operator()"."""
    depth = 0
    for k, ch in enumerate(head):
        if ch == "<":
            depth += 1
        elif ch == ">" and depth:
            depth -= 1
        elif ch == "(" and (depth == 0 or head[:k].rstrip().endswith("operator")):
            before = head[:k].rstrip()
            if before.endswith("operator"):
                return re.findall(r"[\w:~]*operator$", before)[0] + "()"
            m = re.search(r"([\w:~]+)\s*$", before)
            if m:
                return m.group(1)
            return before.split()[-1] if before.split() else "?"  # operator==, ...
    return "?"


def is_function_head(head):
    stripped = head.strip()
    if "(" not in stripped or CONTROL.match(stripped):
        return False
    if SCOPE_KEYWORD.search(stripped.split("(")[0]):
        return False
    if stripped.endswith("=") or re.search(r"=\s*\[", stripped):
        # `auto f = [..](..) {` at namespace scope: a lambda, counted as a function too
        return bool(re.search(r"=\s*\[", stripped)) and bool(re.search(r"\)\s*(mutable\b|->\s*[\w:<>,\s\*&]+)?\s*$", stripped))
    return bool(TAIL.search(stripped)) or bool(CTOR_INIT.search(stripped))


def scan(text):
    """[(first line, last line, name)] of the functions in one file's text."""
    code = blank_code(text)
    functions = []
    stack = []  # "scope", "function", "block", "init"
    head_start = 0  # offset where the current statement began
    in_function_from = None  # (start offset of the header, name) of the open function
    newlines = [k for k, ch in enumerate(code) if ch == "\n"]

    def line_of(offset):
        return bisect.bisect_right(newlines, offset - 1) + 1

    i, n = 0, len(code)
    while i < n:
        c = code[i]
        if c == ";":
            if not stack or stack[-1] == "scope":
                head_start = i + 1
        elif c == "{":
            inside = "function" in stack
            head = code[head_start:i]
            head = ACCESS.sub(lambda m: " " * len(m.group(0)), head)
            if inside:
                stack.append("block")
            elif (SCOPE_KEYWORD.search(head.split("(")[0]) and "(" not in head.split("=")[0]) \
                    or EXTERN_C.search(head.strip()):
                stack.append("scope")
                head_start = i + 1
            elif is_function_head(head):
                prev = code[:i].rstrip()
                if CTOR_INIT.search(head) and prev and (prev[-1].isalnum() or prev[-1] in "_>"):
                    stack.append("init")  # member{value} of an initializer list
                else:
                    first = head_start + (len(head) - len(head.lstrip()))
                    stack.append("function")
                    in_function_from = (first, function_name(head.strip()))
            else:
                stack.append("block")  # an initializer at namespace scope
        elif c == "}":
            kind = stack.pop() if stack else "block"
            if kind == "function":
                first, name = in_function_from
                functions.append((line_of(first), line_of(i), name))
                in_function_from = None
                head_start = i + 1
            elif kind == "scope":
                head_start = i + 1
            elif kind == "block" and (not stack or stack[-1] == "scope"):
                head_start = i + 1
        i += 1
    return functions


def measure(root):
    """[(lines, path, first line, name)] of every function under the FOLDERS of root."""
    found = []
    for folder in FOLDERS:
        base = os.path.join(root, folder)
        for dirpath, dirnames, filenames in os.walk(base):
            dirnames.sort()
            for name in sorted(filenames):
                if not name.endswith(SUFFIXES):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, root).replace(os.sep, "/")
                with open(path, encoding="utf-8", errors="replace") as f:
                    text = f.read()
                for first, last, fname in scan(text):
                    found.append((last - first + 1, rel, first, fname))
    return found


def report(root, allowed, out=sys.stdout):
    """Prints the report; returns the number of functions over the limit that are not allowed."""
    found = measure(root)
    over = sorted((f for f in found if f[0] > LIMIT), key=lambda f: (-f[0], f[1], f[2]))
    errors = 0
    print(f"functions over {LIMIT} lines in {', '.join(FOLDERS)}: {len(over)}", file=out)
    seen = set()
    for lines, rel, first, name in over:
        key = (rel, name)
        seen.add(key)
        if key in allowed:
            note = "allowed" if lines <= allowed[key] else f"allowed at {allowed[key]}, grew to {lines}"
        else:
            note = "NOT ALLOWED"
            errors += 1
        print(f"  {rel}:{first}: {name}: {lines} lines ({note})", file=out)
    for key in sorted(set(allowed) - seen):
        print(f"  stale allow-list entry (no longer over {LIMIT} lines): {key[0]}: {key[1]}", file=out)
    print("the ten longest functions:", file=out)
    for lines, rel, first, name in sorted(found, key=lambda f: (-f[0], f[1], f[2]))[:10]:
        print(f"  {lines:4d}  {rel}:{first}: {name}", file=out)
    if errors:
        print(f"{errors} function(s) over {LIMIT} lines: split them into named steps "
              f"(or, for another owner's file being reshaped now, list them in ALLOWED in {__file__})", file=out)
    return errors


def self_test():
    """A scratch tree with one 100-line function (and traps for the scanner) must fail."""
    tmp = tempfile.mkdtemp(prefix="slface-fnlen-")
    try:
        os.makedirs(os.path.join(tmp, "src", "core"))
        body = "\n".join(f"    x += {k};  // {{ a brace in a comment" for k in range(97))
        text = (
            "#include <string>\n"
            "#define BRACE {\n"
            "namespace slface {\n"
            "namespace {\n"
            "const char* s = \"}}}\";\n"
            "const char* r = R\"x(} { })x\";\n"
            "struct Small { int f() const { return 1; } };\n"
            "}  // namespace\n"
            "int long_one(int x) {\n"  # line 9
            f"{body}\n"
            "    return x;\n"
            "}\n"  # line 108: 100 lines
            "int short_one(int y) { return y + '}'; }\n"
            "}  // namespace slface\n"
        )
        with open(os.path.join(tmp, "src", "core", "scratch.cpp"), "w") as f:
            f.write(text)
        found = {(rel, name): lines for lines, rel, first, name in measure(tmp)}
        want = {("src/core/scratch.cpp", "long_one"): 100, ("src/core/scratch.cpp", "short_one"): 1,
                ("src/core/scratch.cpp", "f"): 1}
        if found != want:
            print(f"self-test: measured {found}, expected {want}")
            return False
        sink = io.StringIO()
        if report(tmp, {}, sink) != 1 or "long_one: 100 lines (NOT ALLOWED)" not in sink.getvalue():
            print("self-test: the 100-line function was not reported:\n" + sink.getvalue())
            return False
        if report(tmp, {("src/core/scratch.cpp", "long_one"): 100}, io.StringIO()) != 0:
            print("self-test: an allowed function was reported as an error")
            return False
        print("self-test: a 100-line function is reported and fails the check; allowed, it passes")
        return True
    finally:
        shutil.rmtree(tmp)


def main(argv):
    args = [a for a in argv[1:] if a != "--self-test"]
    if len(args) > 1 or any(a.startswith("-") for a in args):
        print(__doc__, file=sys.stderr)
        return 2
    root = args[0] if args else os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ok = True
    if "--self-test" in argv[1:]:
        ok = self_test()
    errors = report(root, ALLOWED)
    return 0 if ok and errors == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
