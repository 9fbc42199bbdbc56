"""A strict reader of OpenFOAM dictionaries, to hold OpenFOAM's own reading against.

OpenFOAM's reader forgives what a generator must not get wrong: an entry without its
``;`` swallows the next one (exit code 0), a repeated key silently keeps the last. This
reader reads the text as it is written, line by line: an entry ends at its ``;``, and a
value that runs onto a new line starting with another keyword is a missing ``;``. It
reports repeated keys per scope, follows ``#include`` and resolves ``$name`` macros in
scope, so that its entries can be compared, value by value, with what ``foamDictionary
-expand`` read (granuflow.cfdem.check).

Tokens: comments ``//``, ``/* */``; strings ``"..."``; punctuation ``{ } ( ) [ ] ;``;
words, which may hold balanced parentheses (``div(phi,U)``) as OpenFOAM's do.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

_PUNCT = set("{}()[];")
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


@dataclass(frozen=True)
class Token:
    text: str
    line: int
    newline_before: bool  # the token starts a line

    @property
    def is_string(self) -> bool:
        return self.text.startswith('"')


@dataclass
class Dict:
    """A dictionary: ordered entries, key -> list of tokens (a primitive entry) or Dict."""

    entries: dict = field(default_factory=dict)
    lines: dict = field(default_factory=dict)  # key -> line where it was written
    unresolved: set = field(default_factory=set)  # keys whose value holds a macro or directive we do not expand

    def get(self, path: str, default=None):
        """The entry at ``a/b/c`` (sub-dictionaries), or default."""
        node = self
        for part in path.split("/"):
            if not isinstance(node, Dict) or part not in node.entries:
                return default
            node = node.entries[part]
        return node

    def words(self, path: str) -> list[str] | None:
        """A primitive entry's tokens as text (None if absent or a dictionary)."""
        v = self.get(path)
        return [t.text for t in v] if isinstance(v, list) else None

    def word(self, path: str) -> str | None:
        """A one-token entry's text without quotes (None if absent, a dictionary or several tokens)."""
        w = self.words(path)
        return w[0].strip('"') if w and len(w) == 1 else None


@dataclass(frozen=True)
class Issue:
    line: int
    key: str
    message: str


@dataclass
class Parsed:
    root: Dict
    issues: list  # Issue: syntax, repeated keys, missing ';'


def tokenize(text: str) -> tuple[list[Token], list[Issue]]:
    tokens, issues = [], []
    i, n, line = 0, len(text), 1
    fresh = True  # at the start of a line (only whitespace so far)
    while i < n:
        c = text[i]
        if c == "\n":
            line, fresh, i = line + 1, True, i + 1
            continue
        if c.isspace():
            i += 1
            continue
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            if j < 0:
                issues.append(Issue(line, "", "unclosed /* comment"))
                break
            line += text.count("\n", i, j)
            i = j + 2
            continue
        start_line = line
        if c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                if text[j] == "\\":
                    j += 1
                elif text[j] == "\n":
                    line += 1
                j += 1
            if j >= n:
                issues.append(Issue(start_line, "", "unclosed quote"))
                break
            tokens.append(Token(text[i:j + 1], start_line, fresh))
            i = j + 1
        elif c in _PUNCT:
            tokens.append(Token(c, line, fresh))
            i += 1
        else:  # word or number; a word may hold balanced parentheses, as OpenFOAM's do
            j, depth = i, 0
            while j < n:
                ch = text[j]
                if ch.isspace() or ch in '";{}[]' or text.startswith("//", j) or text.startswith("/*", j):
                    break
                if ch == "(":
                    if j == i or _NUMBER.match(text[i:j]):  # "3(1 2 3)": a count, then a list
                        break
                    depth += 1
                elif ch == ")":
                    if depth == 0:
                        break
                    depth -= 1
                j += 1
            tokens.append(Token(text[i:j], line, fresh))
            i = j
        fresh = False
    return tokens, issues


def is_number(text: str) -> bool:
    return bool(_NUMBER.match(text))


def _looks_like_key(tok: Token) -> bool:
    """A token that would start a new entry: a word starting with a letter, a quoted key or a directive."""
    t = tok.text
    return (t[0].isalpha() or t[0] in '"#$') and not is_number(t)


class _Parser:
    def __init__(self, path: Path, tokens: list[Token], issues: list[Issue], depth: int = 0):
        self.path, self.toks, self.issues, self.i, self.depth = path, tokens, issues, 0, depth

    def parse(self) -> Dict:
        d = self._dict(top=True, scopes=[])
        return d

    def _peek(self):
        return self.toks[self.i] if self.i < len(self.toks) else None

    def _dict(self, top: bool, scopes: list[Dict], prefix: str = "") -> Dict:
        d = Dict()
        chain = [d, *scopes]
        while True:
            tok = self._peek()
            if tok is None:
                if not top:
                    self.issues.append(Issue(self.toks[-1].line if self.toks else 0, prefix.rstrip("/"),
                                             "missing '}' at end of file"))
                return d
            if tok.text == "}":
                self.i += 1
                if top:
                    self.issues.append(Issue(tok.line, "", "unexpected '}' (too many closing braces)"))
                    continue
                return d
            if tok.text == ";":  # an empty statement is legal
                self.i += 1
                continue
            self.i += 1
            key = tok.text
            if key.startswith("#include"):
                self._include(key, tok, d, chain)
                continue
            if key.startswith("#"):  # another directive (#inputMode, #remove, ...): skip its argument
                arg = self._peek()
                if arg is not None and not arg.newline_before:
                    self.i += 1
                d.unresolved.add(key)
                continue
            if key.startswith("$") and (self._peek() is None or self._peek().text == ";"):
                d.unresolved.add(key)  # `$dict;` merges another dictionary in: not expanded here
                continue
            nxt = self._peek()
            if nxt is not None and nxt.text == "{":
                self.i += 1
                value = self._dict(top=False, scopes=chain, prefix=f"{prefix}{key}/")
            else:
                value = self._primitive(prefix + key, tok)
                if value is None:
                    continue
                value = self._expand(value, chain, d, key)
            self._store(d, key, value, tok, prefix)

    def _store(self, d: Dict, key: str, value, tok: Token, prefix: str) -> None:
        if key in d.entries:
            self.issues.append(Issue(tok.line, prefix + key, f"repeated key (first at line {d.lines[key]}); "
                                     "OpenFOAM silently keeps the last"))
        d.entries[key] = value
        d.lines[key] = tok.line

    def _primitive(self, key: str, key_tok: Token) -> list[Token] | None:
        """Tokens up to the entry's ';' at bracket depth 0; a missing ';' is reported and the entry
        ends at the end of its line, where the writer meant it to."""
        out, depth = [], 0
        while True:
            tok = self._peek()
            if tok is None:
                self.issues.append(Issue(key_tok.line, key, "missing ';' at end of file"))
                return out
            if depth == 0 and tok.text == ";":
                self.i += 1
                return out  # may be empty: `p ;` in fluxRequired is an entry without a value
            if depth == 0 and tok.text == "}":
                self.issues.append(Issue(key_tok.line, key, "missing ';' before '}'"))
                return out
            if depth == 0 and out and tok.newline_before and _looks_like_key(tok):
                self.issues.append(Issue(key_tok.line, key, f"missing ';': OpenFOAM reads the next line "
                                         f"('{tok.text} ...') into this entry"))
                return out
            if tok.text in "([{":  # `{` inside a value: a dictionary in a list (blockMesh's boundary)
                depth += 1
            elif tok.text in ")]}":
                depth -= 1
            out.append(tok)
            self.i += 1

    def _expand(self, value: list[Token], chain: list[Dict], here: Dict, key: str) -> list[Token]:
        """Replace `$name` tokens by the tokens of `name` in scope; unknown forms mark the key unresolved."""
        out = []
        for tok in value:
            if tok.text.startswith("$") and len(tok.text) > 1:
                name = tok.text[1:]
                found = next((s.entries[name] for s in chain if name in s.entries), None)
                if isinstance(found, list):
                    out.extend(found)
                    continue
                here.unresolved.add(key)
            elif tok.text.startswith("#"):
                here.unresolved.add(key)
            out.append(tok)
        return out

    def _include(self, directive: str, tok: Token, d: Dict, chain: list[Dict]) -> None:
        arg = self._peek()
        if directive in ("#includeEtc", "#includeFunc", "#includeModel") or self.depth > 8:
            if arg is not None and not arg.newline_before:
                self.i += 1  # OpenFOAM's own files (or a function name): not expanded here
            d.unresolved.add(directive)
            return
        if arg is None or not arg.is_string:
            self.issues.append(Issue(tok.line, directive, f"{directive} needs a quoted file name"))
            return
        self.i += 1
        target = (self.path.parent / arg.text.strip('"')).resolve()
        if not target.exists():
            if directive != "#includeIfPresent":
                self.issues.append(Issue(tok.line, directive, f"cannot open include file {arg.text}"))
            return
        sub_tokens, sub_issues = tokenize(target.read_text(errors="replace"))
        self.issues.extend(Issue(i.line, i.key, f"{target.name}: {i.message}") for i in sub_issues)
        sub = _Parser(target, sub_tokens, self.issues, self.depth + 1)._dict(top=True, scopes=chain)
        for k, v in sub.entries.items():
            d.entries[k] = v
            d.lines[k] = tok.line
        d.unresolved |= sub.unresolved


def parse_text(text: str, path: Path = Path("dictionary")) -> Parsed:
    tokens, issues = tokenize(text)
    root = _Parser(Path(path), tokens, issues).parse()
    return Parsed(root, issues)


def parse(path: str | Path) -> Parsed:
    path = Path(path)
    return parse_text(path.read_text(errors="replace"), path)


def same_value(a: list[str], b: list[str]) -> bool:
    """Token lists equal, numbers compared as numbers (1.0 = 1, 1e-06 = 0.000001)."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if x == y:
            continue
        if is_number(x) and is_number(y) and float(x) == float(y):
            continue
        return False
    return True


def flatten(d: Dict, prefix: str = "") -> dict[str, list[str] | None]:
    """Every entry as path -> tokens (None for a dictionary), skipping unresolved ones."""
    out = {}
    for k, v in d.entries.items():
        if k in d.unresolved:
            continue
        path = prefix + k
        if isinstance(v, Dict):
            out[path] = None
            out.update(flatten(v, path + "/"))
        else:
            out[path] = [t.text for t in v]
    return out
