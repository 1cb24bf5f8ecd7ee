"""Every command in the docs is run by a test or a script, so none goes stale.

This test reads every command line in the fenced code blocks marked sh, bash, shell or console of
README.md and docs/*.md (with `\\` continuations, `$ ` prompts, comments after `#`, environment
assignments, `sudo` and `ip netns exec` before the command, `&&`/`;`/`|` chains and a trailing
`&`; `[...]` in a synopsis is optional). Each command must be covered in one of three ways, or the
test fails naming its file and line:
  1. run here (RUNS): cheap, safe commands, run as written (a synopsis with and without its
     optional parts) in a temporary directory with build/bin/ for the installed paths; the exit
     code must be the documented one;
  2. run by a script or test that CI runs (deploy/*.sh, tests/**, .ci/run): the same executable,
     subcommand and flags are found in that file's code (comments and docstrings do not count),
     the subcommand and flags within a few lines of each other;
  3. listed in ALLOWLIST with the reason it cannot run in CI (root, hosts, systemd, a .deb).
Independently, for every hapnet-* invocation in the docs (also allowlisted ones and the
`hapnet-...` spans in prose), each option must be in that executable's (sub)command --help, and
every repo path named by a command or starting a code span in prose (deploy/..., tests/...) must
exist; options of the repo's own scripts must appear in the script. Stale flags and moved files
thus fail here, not at a reader. The match in CI files is textual: it proves the command's shape
is run there, not its exact arguments.

Run: ctest -R doc_commands, or HAPNET_BUILD=build HAPNET_SOURCE=. /usr/bin/python3 -m pytest -q
tests/docs. It starts no DDS node (the node commands are covered by the integration tests).
`/usr/bin/python3 tests/docs/test_doc_commands.py` prints how each command is covered.
"""
import ast
import glob
import io
import os
import re
import shlex
import subprocess
import tokenize

import pytest

SOURCE = os.path.abspath(os.environ.get("HAPNET_SOURCE") or
                         os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.path.abspath(os.environ.get("HAPNET_BUILD") or os.path.join(SOURCE, "build"))
BIN = os.path.join(BUILD, "bin")

DOC_LANGS = {"sh", "bash", "shell", "console"}
# Installed locations (CMakeLists.txt install rules) and where they are in the trees.
INSTALLED = (("/usr/share/hapnet/", "deploy/"), ("/usr/local/share/hapnet/", "deploy/"),
             ("/usr/bin/hapnet-", "build/bin/hapnet-"), ("/usr/local/bin/hapnet-", "build/bin/hapnet-"))
# Executables whose --help would start them: their usage comes from a run without arguments.
USAGE_WITHOUT_ARGS = {"hapnet-test-fastdds"}
# Built only with an optional dependency (HAPNET_INTEROP and Fast DDS).
OPTIONAL_BINARIES = {"hapnet-test-fastdds"}

# 1. Run here. match: a regex on the command's required part ("exe [sub] args..."); the
# synopsis is run as written without its optional parts and, with "full", with all of them
# (the first of each `A | B`), after replacing the placeholders. rc: the documented exit code.
RUNS = [
    {"match": r"^hapnet-sim --scenario deploy/scenarios/\S+\.yaml --output \S+$", "full": True},
    {"match": r"^hapnet-analyzer offline --input rec\.csv", "full": True,
     "placeholders": {"a,b,...": "-100,25,70,110,150"}},
    {"match": r"^make-credentials\.sh --out \S+ --prefix \w+ --domains \S+$"},
]

# 3. Cannot run in CI. match: a regex on the command's required part; the reason.
ALLOWLIST = [
    (r"^demo\.sh$", "installs packages (apt) and rebuilds before its 23 s run; CI runs "
     "deploy/test.sh (the same deploy/build.sh) and the three processes in "
     "loopback_three_processes"),
    (r"^apt install \./build-deb/hapnet_\*\.deb$", "installs a .deb into this machine (root)"),
    (r"^(systemctl enable --now|journalctl -fu) hapnet-", "systemd units on the real hosts"),
    (r"^your_fast_dds_program$", "a placeholder for the reader's own Fast DDS program"),
    (r"^test_two_host\.py --build build --source \. --keep$", "root for network namespaces; "
     "CTest two_host_netns runs it without --keep (it keeps the work folder for a human)"),
    (r"^netns\.sh cut slave$", "root; test_two_host.py cuts the veth itself with `ip link set` "
     "to time the cut (the same command as netns.sh cut)"),
    (r"^netns\.sh partition$", "root; test_two_host.py isolates the switch ports itself with "
     "`bridge link set ... isolated on` to time the cut (the command of netns.sh partition), "
     "and runs netns.sh heal"),
]

SHELL_BUILTINS = {"cd", "export", "source", ".", "set", "true"}
WRAPPERS = {"sudo", "env", "exec", "nohup", "time"}
WINDOW = 15       # lines of a CI file within which a command's subcommand and flags must appear


# ----------------------------------------------------------------------------------------------
# Extraction
class Command:
    def __init__(self, path, line, text, required, full):
        self.path, self.line, self.text = path, line, text
        self.required = required      # tokens without the optional [...] parts
        self.full = full              # tokens with every optional part
        self.env, self.required = split_env(required)
        _, self.full = split_env(full)
        self.exe, self.args = executable(self.required)
        _, self.full_args = executable(self.full)
        self.name = os.path.basename(self.exe) if self.exe else ""
        a = self.args
        self.sub = a[0] if a and re.match(r"^[a-z][a-z0-9_-]*$", a[0]) else None
        self.flags = flags_of(self.args)
        after_exe = text.split(self.exe, 1)[1] if self.exe and self.exe in text else text
        self.all_flags = flags_of(self.full_args + option_tokens(after_exe))

    @property
    def where(self):
        return "%s:%d" % (self.path, self.line)

    @property
    def signature(self):
        return " ".join([self.name] + self.args)

    def __repr__(self):
        return "%s: %s" % (self.where, self.text)


def fenced_blocks(text):
    """(first line number, [lines]) of each fenced block in a DOC_LANGS language."""
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"^\s*(`{3,}|~{3,})\s*([\w+-]*)", lines[i])
        if not m:
            i += 1
            continue
        fence, lang = m.group(1), m.group(2).lower()
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        if lang in DOC_LANGS:
            yield lang, i + 2, lines[i + 1:j]
        i = j + 1


def strip_comment(line):
    """The line without a `#` comment (a `#` at the start of a word, outside quotes)."""
    quote = None
    for k, c in enumerate(line):
        if quote:
            if c == quote:
                quote = None
        elif c in "'\"":
            quote = c
        elif c == "#" and (k == 0 or line[k - 1].isspace()):
            return line[:k].rstrip()
    return line.rstrip()


def logical_lines(lang, lines, first):
    """(line number, command text) with continuations joined, prompts and comments dropped."""
    k = 0
    while k < len(lines):
        start, raw = first + k, lines[k]
        k += 1
        s = raw.strip()
        if lang == "console":
            if not s.startswith("$ "):
                continue          # output
        if s.startswith("$ "):
            s = s[2:]
        s = strip_comment(s)
        while s.endswith("\\") and k < len(lines):
            s = s[:-1].rstrip() + " " + strip_comment(lines[k].strip())
            k += 1
        if s:
            yield start, s


def split_segments(s):
    """A command line split at &&, ||, ;, | and & (outside quotes and [...]), without ( )."""
    out, cur, quote, depth, k = [], "", None, 0, 0
    while k < len(s):
        c = s[k]
        if quote:
            cur += c
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
            cur += c
        elif c == "[":
            depth += 1
            cur += c
        elif c == "]":
            depth -= 1
            cur += c
        elif depth == 0 and c in "&|;":
            out.append(cur)
            cur = ""
            if k + 1 < len(s) and s[k + 1] == c:
                k += 1
        else:
            cur += c
        k += 1
    out.append(cur)
    return [seg.strip().strip("()").strip() for seg in out if seg.strip().strip("()").strip()]


def drop_optional(s):
    while True:
        t = re.sub(r"\[[^\[\]]*\]", " ", s)
        if t == s:
            return s
        s = t


def keep_optional(s):
    """Every optional part kept; of `A | B` inside brackets, A."""
    while True:
        t = re.sub(r"\[([^\[\]]*)\]", lambda m: " " + m.group(1).split(" | ")[0] + " ", s)
        if t == s:
            return s
        s = t


def tokens(s):
    try:
        return shlex.split(s)
    except ValueError:
        return s.split()


def option_tokens(text):
    """Every option written in the text, also those in [...] and after | (for the flag check)."""
    return [t.strip("[]") for t in text.replace("|", " ").split() if t.strip("[]").startswith("-")]


def split_env(toks):
    env, k = {}, 0
    while k < len(toks) and re.match(r"^[A-Za-z_]\w*=", toks[k]):
        n, v = toks[k].split("=", 1)
        env[n] = v
        k += 1
    return env, toks[k:]


def executable(toks):
    """(executable, arguments) after the wrappers; `bash x.sh` and `python3 x.py` are x.sh/x.py."""
    toks = list(toks)
    while toks:
        if toks[0] in WRAPPERS:
            toks = toks[1:]
            while toks and toks[0].startswith("-"):
                toks = toks[1:]
            _, toks = split_env(toks)
        elif toks[:3] == ["ip", "netns", "exec"] and len(toks) > 4:
            toks = toks[4:]
        else:
            break
    if not toks:
        return "", []
    if os.path.basename(toks[0]) in ("bash", "sh") and len(toks) > 1 and toks[1].endswith(".sh"):
        return toks[1], toks[2:]
    if os.path.basename(toks[0]).startswith("python") and len(toks) > 1 and toks[1].endswith(".py"):
        return toks[1], toks[2:]
    return toks[0], toks[1:]


def flags_of(args):
    out = []
    for a in args:
        if re.match(r"^--?[A-Za-z]", a):
            f = a.split("=", 1)[0]
            if f not in out:
                out.append(f)
    return out


def commands_in(path, text):
    out = []
    for lang, first, lines in fenced_blocks(text):
        for line, s in logical_lines(lang, lines, first):
            for seg in split_segments(s):
                c = Command(path, line, seg, tokens(drop_optional(seg)), tokens(keep_optional(seg)))
                if c.exe and c.exe not in SHELL_BUILTINS:
                    out.append(c)
    return out


def doc_files():
    return ["README.md"] + sorted(os.path.relpath(p, SOURCE)
                                  for p in glob.glob(os.path.join(SOURCE, "docs", "*.md")))


def read(rel):
    with open(os.path.join(SOURCE, rel), encoding="utf-8") as f:
        return f.read()


def all_commands():
    out = []
    for rel in doc_files():
        out += commands_in(rel, read(rel))
    return out


COMMANDS = all_commands()


def run_spec(cmd):
    for spec in RUNS:
        if re.search(spec["match"], cmd.signature):
            return spec
    return None


def allowlisted(cmd):
    for pattern, reason in ALLOWLIST:
        if re.search(pattern, cmd.signature):
            return reason
    return None


# ----------------------------------------------------------------------------------------------
# The files CI runs, as code only (no comments, no docstrings)
def ci_files():
    files = [".ci/run"] + sorted(os.path.relpath(p, SOURCE)
                                 for p in glob.glob(os.path.join(SOURCE, "deploy", "*.sh")))
    for dirpath, _, names in os.walk(os.path.join(SOURCE, "tests")):
        for n in names:
            if n.endswith((".py", ".sh", ".cpp", ".cmake")) or n == "CMakeLists.txt":
                rel = os.path.relpath(os.path.join(dirpath, n), SOURCE)
                if not rel.startswith(os.path.join("tests", "docs")):
                    files.append(rel)
    return files


def python_code_lines(text):
    """The lines with comments and docstrings blanked."""
    lines = text.split("\n")
    try:
        tree = ast.parse(text)
    except SyntaxError:
        return lines
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) and isinstance(
                    getattr(body[0], "value", None), ast.Constant) and isinstance(
                    body[0].value.value, str):
                for n in range(body[0].lineno - 1, body[0].end_lineno):
                    lines[n] = ""
    try:
        for tok in tokenize.generate_tokens(io.StringIO("\n".join(lines)).readline):
            if tok.type == tokenize.COMMENT:
                r, c = tok.start
                lines[r - 1] = lines[r - 1][:c]
    except (tokenize.TokenError, IndentationError):
        pass
    return lines


def code_lines(rel):
    """The lines that run something: no comments or docstrings, no option definitions
    (argparse, pytest addoption), no echo/printf messages."""
    text = read(rel)
    if rel.endswith(".py"):
        return [re.sub(r"\b(add_argument|addoption|add_option)\(.*$", "", l)
                for l in python_code_lines(text)]
    if rel.endswith(".cpp"):
        return [re.sub(r"//.*$", "", l) for l in text.split("\n")]
    return [re.sub(r"(?<![\w$-])(echo|printf)\b.*$", "", strip_comment(l))
            for l in text.split("\n")]


CI_CODE = {}


def ci_code(rel):
    if rel not in CI_CODE:
        CI_CODE[rel] = code_lines(rel)
    return CI_CODE[rel]


def word_re(w, quoted):
    """w as a shell word, or (in Python and C++) as a quoted string or its start."""
    e = re.escape(w)
    if quoted:
        return re.compile(r"[\"']%s(?:[\"'=])" % e)
    return re.compile(r"(?<![\w./-])%s(?![\w-])" % e)


def exe_aliases(cmd, rel, lines):
    """How a file names the executable: its name; for hapnet-X also "X" (the itest key) and
    HAPNET_X (a C++ macro); and variables assigned from a line that names it."""
    name = cmd.name
    pats = [re.compile(r"(?<![\w-])%s(?![\w-])" % re.escape(name))]
    if name.startswith("hapnet-"):
        key = name[len("hapnet-"):]
        pats.append(re.compile(r"[\"']%s[\"']" % re.escape(key)))
        pats.append(re.compile(r"\bHAPNET_%s\b" % re.escape(key.upper().replace("-", "_"))))
    variables = set()
    for l in lines:
        m = re.match(r"^\s*([A-Za-z_]\w*)\s*=", l)
        if m and any(p.search(l) for p in pats):
            variables.add(m.group(1))
    pats += [re.compile(r"\b%s\b" % re.escape(v)) for v in variables]
    return pats


REACHED = []


def ci_reached():
    """The CI files that CI really runs: .ci/run, tests/** (ctest) and the deploy scripts they
    name in their code, transitively (deploy/demo.sh, loopback.sh, package-test.sh are not)."""
    if REACHED:
        return REACHED[0]
    files = ci_files()
    reached = {f for f in files if not f.startswith("deploy" + os.sep)}
    todo = list(reached)
    while todo:
        text = "\n".join(ci_code(todo.pop()))
        for f in files:
            if f not in reached and re.search(r"(?<![\w-])%s\b" % re.escape(os.path.basename(f)),
                                              text):
                reached.add(f)
                todo.append(f)
    REACHED.append(reached)
    return reached


def found_in_ci(cmd):
    """(file, line) of the CI file that runs this command, or None. Of several, one that CI
    runs, then one that names most of the command's arguments (config files and such)."""
    own = os.path.normpath(repo_path(cmd.exe) or cmd.exe)
    reached = ci_reached()
    values = {os.path.splitext(os.path.basename(a))[0] for a in cmd.args
              if not a.startswith("-") and len(os.path.basename(a)) > 2}
    best = None
    for rel in ci_files():
        if os.path.normpath(rel) == own:
            continue       # a script does not cover itself
        lines = ci_code(rel)
        aliases = exe_aliases(cmd, rel, lines)
        if not any(p.search(l) for l in lines for p in aliases):
            continue
        quoted = rel.endswith((".py", ".cpp"))
        words = ([cmd.sub] if cmd.sub else []) + cmd.flags
        pats = [word_re(w, quoted) for w in words]
        for start in range(len(lines)):
            if not any(p.search(lines[start]) for p in pats + aliases):
                continue
            window = "\n".join(lines[start:start + WINDOW])
            if all(p.search(window) for p in pats) and any(p.search(window) for p in aliases):
                code = "\n".join(lines)
                score = (rel in reached, sum(v in code for v in values))
                if best is None or score > best[0]:
                    best = (score, rel, start + 1)
                break
    return best[1:] if best else None


# ----------------------------------------------------------------------------------------------
# --help of the executables
HELP = {}


def help_text(name, sub):
    key = (name, sub)
    if key not in HELP:
        exe = os.path.join(BIN, name)
        argv = [exe] if name in USAGE_WITHOUT_ARGS else [exe] + ([sub] if sub else []) + ["--help"]
        r = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           timeout=20, stdin=subprocess.DEVNULL)
        HELP[key] = (r.returncode, r.stdout)
    return HELP[key]


def help_options(text):
    return set(re.findall(r"(?<![\w-])(--?[A-Za-z][\w-]*)", text))


def subcommands(name):
    rc, text = help_text(name, None)
    if name in USAGE_WITHOUT_ARGS:
        m = re.search(r"usage: \S+ ([\w|]+)", text)
        return set(m.group(1).split("|")) if m else set()
    m = re.search(r"^Subcommands:\n((?:  .*\n?)*)", text, re.M)
    return {l.split()[0] for l in m.group(1).splitlines() if l.strip()} if m else set()


def option_problems(name, sub, opts, where, families=False):
    """Options of a hapnet-* invocation missing from its --help (families: `--sweep` stands for
    `--sweep-*`, as prose writes it)."""
    if not os.path.exists(os.path.join(BIN, name)):
        if name in OPTIONAL_BINARIES:
            return []
        return ["%s: %s is not built (%s)" % (where, name, BIN)]
    subs = subcommands(name)
    if subs and sub not in subs:
        return ["%s: %s has no subcommand %r (it has %s)" % (where, name, sub, sorted(subs))]
    rc, text = help_text(name, sub if subs else None)
    if rc != 0 and name not in USAGE_WITHOUT_ARGS:
        return ["%s: %s --help exits %d" % (where, " ".join(filter(None, [name, sub])), rc)]
    known = help_options(text)
    out = []
    for o in opts:
        if o in known or (families and any(k.startswith(o + "-") for k in known)):
            continue
        out.append("%s: %s has no option %s" % (where, " ".join(filter(None, [name, sub])), o))
    return out


def script_option_problems(cmd):
    """Options and subcommand of a repo script (deploy/..., tests/...) that it does not know."""
    rel = os.path.normpath(repo_path(cmd.exe) or "")
    if not rel or not os.path.isfile(os.path.join(SOURCE, rel)):
        return []
    out = []
    for o in cmd.all_flags + ([cmd.sub] if cmd.sub else []):
        if not script_knows(rel, o):
            out.append("%s: %s does not know %s" % (cmd.where, rel, o))
    return out


# ----------------------------------------------------------------------------------------------
# Paths
TOP = sorted(d for d in os.listdir(SOURCE) if os.path.isdir(os.path.join(SOURCE, d))
             and not d.startswith(".") and d not in ("build", "out")) + [".ci"]


def repo_path(tok):
    """The repo-relative path a token names (installed paths mapped back), or None."""
    for inst, repo in INSTALLED:
        if tok.startswith(inst):
            tok = repo + tok[len(inst):]
    tok = tok[2:] if tok.startswith("./") else tok
    if re.search(r"[*?{}<>$]", tok) or "/" not in tok:
        return None
    if tok.split("/")[0] in TOP and not tok.startswith("build/"):
        return tok
    return None


def path_problems(cmd):
    out = []
    toks = cmd.full + list(cmd.env.values())
    toks += [t.split("=", 1)[1] for t in cmd.full if t.startswith("-") and "=" in t]
    for t in toks:
        p = repo_path(t)
        if p and not os.path.exists(os.path.join(SOURCE, p)):
            out.append("%s: %s does not exist (%s)" % (cmd.where, p, t))
    return out


def hapnet_invocations(cmd):
    return cmd.name.startswith("hapnet-") and (cmd.exe.startswith(("build/bin/", "/usr/"))
                                               or "/" not in cmd.exe)


def prose_spans(text):
    """(line number, text) of each `code span` outside fenced blocks."""
    in_fence = False
    for n, line in enumerate(text.split("\n"), 1):
        if re.match(r"^\s*(```|~~~)", line):
            in_fence = not in_fence
        elif not in_fence:
            for span in re.findall(r"`([^`]+)`", line):
                yield n, span


def inline_invocations(rel, text):
    """(where, exe, sub, options) of `hapnet-... --opt` spans in prose, outside fenced blocks."""
    out = []
    for n, span in prose_spans(text):
        toks = span.split()
        if not toks or not re.match(r"^(build/bin/)?hapnet-[a-z-]+$", toks[0]):
            continue
        name = os.path.basename(toks[0])
        sub = toks[1] if len(toks) > 1 and re.match(r"^[a-z]+$", toks[1]) else None
        opts = []
        for t in toks[1:]:
            for part in t.strip("[]").split("/"):
                if re.match(r"^--?[A-Za-z]", part):
                    opts.append(part.split("=", 1)[0])
        if opts or sub:
            out.append(("%s:%d" % (rel, n), name, sub, opts))
    return out


def inline_paths(rel, text):
    """(where, path, options) of the `path ...` spans in prose that start with a repo path."""
    out = []
    for n, span in prose_spans(text):
        toks = span.split()
        p = repo_path(toks[0].rstrip(":,")) if toks else None
        if p:
            out.append(("%s:%d" % (rel, n), p,
                        [t.split("=", 1)[0] for t in toks[1:] if t.startswith("--")]))
    return out


def script_knows(path, opt):
    """A repo script's text (or, for a test, its folder's Python helpers) names this option."""
    texts = [read(path)]
    if path.startswith("tests" + os.sep) and path.endswith(".py"):
        texts += [read(os.path.relpath(h, SOURCE)) for h in
                  glob.glob(os.path.join(SOURCE, os.path.dirname(path), "*.py"))]
    return any(re.search(r"(?<![\w-])%s(?![\w-])" % re.escape(opt), t) for t in texts)


# ----------------------------------------------------------------------------------------------
# The checks
def coverage_problems(commands):
    out = []
    for c in commands:
        if run_spec(c) or allowlisted(c):
            continue
        if not found_in_ci(c):
            out.append("%s: `%s` is not run by this test, not found in a CI script "
                       "(.ci/run, deploy/*.sh, tests/**) and not allowlisted"
                       % (c.where, c.text))
    return out


def test_docs_have_commands():
    assert len(COMMANDS) > 20, "found only %d commands: is the extraction broken?" % len(COMMANDS)


def test_every_command_is_covered():
    problems = coverage_problems(COMMANDS)
    assert not problems, "\n".join(problems)


def test_allowlist_is_needed():
    """Each allowlist entry matches a doc command that nothing else covers."""
    problems = []
    for pattern, reason in ALLOWLIST:
        hits = [c for c in COMMANDS if re.search(pattern, c.signature)]
        if not hits:
            problems.append("allowlist entry %r matches no command in the docs" % pattern)
        for c in hits:
            ci = found_in_ci(c)
            if ci:
                problems.append("%s: allowlisted, but %s:%d runs it" % ((c.where,) + ci))
    for spec in RUNS:
        if not any(re.search(spec["match"], c.signature) for c in COMMANDS):
            problems.append("RUNS entry %r matches no command in the docs" % spec["match"])
    assert not problems, "\n".join(problems)


def test_hapnet_options_exist():
    problems = []
    for c in COMMANDS:
        if hapnet_invocations(c):
            problems += option_problems(c.name, c.sub, c.all_flags, c.where)
    for rel in doc_files():
        for where, name, sub, opts in inline_invocations(rel, read(rel)):
            problems += option_problems(name, sub, opts, where, families=True)
    assert not problems, "\n".join(problems)


def test_script_options_exist():
    problems = []
    for c in COMMANDS:
        problems += script_option_problems(c)
    for rel in doc_files():
        for where, path, opts in inline_paths(rel, read(rel)):
            if os.path.isfile(os.path.join(SOURCE, path)):
                problems += ["%s: %s does not know %s" % (where, path, o)
                             for o in opts if not script_knows(path, o)]
    assert not problems, "\n".join(problems)


def test_referenced_files_exist():
    problems = []
    for c in COMMANDS:
        problems += path_problems(c)
    for rel in doc_files():
        problems += ["%s: %s does not exist" % (where, path)
                     for where, path, _ in inline_paths(rel, read(rel))
                     if not os.path.exists(os.path.join(SOURCE, path))]
        if hapnet_invocations(c) and c.exe.startswith("build/bin/") and \
                not os.path.exists(os.path.join(BUILD, c.exe[len("build/"):])) and \
                c.name not in OPTIONAL_BINARIES:
            problems.append("%s: %s is not built" % (c.where, c.exe))
    assert not problems, "\n".join(problems)


# ----------------------------------------------------------------------------------------------
# 1. The commands run here
@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A folder that looks like the source tree (deploy/, tests/, docs/, build/ linked), with a
    small recording rec.csv for the analyzer's commands."""
    d = tmp_path_factory.mktemp("doc_commands")
    for name in ("deploy", "tests", "docs"):
        os.symlink(os.path.join(SOURCE, name), d / name)
    os.symlink(BUILD, d / "build")
    r = subprocess.run([os.path.join(BIN, "hapnet-sim"), "--scenario",
                        os.path.join(SOURCE, "deploy", "scenarios", "paper.yaml"), "--output",
                        str(d / "rec.csv"), "--duration", "1", "--record-rate", "1000", "-q"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return d


def runnable_argv(cmd, toks, spec):
    """The argv of a doc command as run here: installed paths and bare hapnet-* from build/bin."""
    toks = list(toks)
    for k, t in enumerate(toks):
        for old, new in (spec.get("placeholders") or {}).items():
            t = t.replace(old, new)
        for inst, repo in INSTALLED:
            if t.startswith(inst):
                t = repo + t[len(inst):]
        if k == 0 and re.match(r"^hapnet-[a-z-]+$", t):
            t = "build/bin/" + t
        toks[k] = t
    env, toks = split_env(toks)
    exe, args = executable(toks)
    if exe.endswith(".sh"):
        return env, ["bash", exe] + args
    if exe.endswith(".py"):
        return env, ["/usr/bin/python3", exe] + args
    return env, [exe] + args


RUN_CASES = [(c, form) for c in COMMANDS if run_spec(c)
             for form in (("required", "full") if run_spec(c).get("full") else ("required",))]


@pytest.mark.parametrize("cmd,form", RUN_CASES,
                         ids=["%s-%s" % (c.where, f) for c, f in RUN_CASES])
def test_run(workdir, cmd, form):
    spec = run_spec(cmd)
    toks = cmd.required if form == "required" else cmd.full
    env, argv = runnable_argv(cmd, toks, spec)
    full_env = dict(os.environ, **cmd.env, **env)
    r = subprocess.run(argv, cwd=workdir, env=full_env, capture_output=True, text=True,
                       timeout=40, stdin=subprocess.DEVNULL)
    want = spec.get("rc", 0)
    assert r.returncode == want, "%s: `%s` exits %d, the docs say %d\n%s%s" % (
        cmd.where, " ".join(argv), r.returncode, want, r.stdout[-2000:], r.stderr[-2000:])


# ----------------------------------------------------------------------------------------------
# The checker itself must be able to fail
FAKE_DOC = """
```sh
$ build/bin/hapnet-sim --scenario deploy/scenarios/paper.yaml --no-such-flag 3   # stale flag
hapnet-analyzer offline -i deploy/scenarios/moved-away.csv -o x.csv
hapnet-frobnicate --now \\
    --really
```
"""


def test_checker_catches_stale_commands():
    cmds = commands_in("fake.md", FAKE_DOC)
    assert [(c.where, c.name) for c in cmds] == [
        ("fake.md:3", "hapnet-sim"), ("fake.md:4", "hapnet-analyzer"),
        ("fake.md:5", "hapnet-frobnicate")]
    assert cmds[2].flags == ["--now", "--really"]
    opts = option_problems(cmds[0].name, cmds[0].sub, cmds[0].all_flags, cmds[0].where)
    assert opts == ["fake.md:3: hapnet-sim has no option --no-such-flag"], opts
    paths = path_problems(cmds[1])
    assert paths and "moved-away.csv does not exist" in paths[0], paths
    uncovered = coverage_problems(cmds)
    assert any(p.startswith("fake.md:5: `hapnet-frobnicate") for p in uncovered), uncovered


def report():
    """How each doc command is covered (python3 tests/docs/test_doc_commands.py)."""
    counts = {"run": 0, "ci": 0, "allowlisted": 0, "NOT COVERED": 0}
    for c in COMMANDS:
        ci = None if run_spec(c) or allowlisted(c) else found_in_ci(c)
        how = ("run" if run_spec(c) else "allowlisted" if allowlisted(c) else
               "ci" if ci else "NOT COVERED")
        counts[how] += 1
        note = ("%s:%d%s" % (ci + ("" if ci[0] in ci_reached() else " (not run by CI)",))
                if ci else (allowlisted(c) or "")[:40])
        print("%-24s %-12s %-40s %s" % (c.where, how, note, c.text))
    print(", ".join("%d %s" % (n, k) for k, n in counts.items()))


if __name__ == "__main__":
    report()
