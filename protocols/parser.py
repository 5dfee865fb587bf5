"""Read script text into a :class:`ScriptSyntax` with the grammar in ``grammar.lark``.

Every syntax error becomes a :class:`ScriptError` naming file, line, column and what was expected;
a module set whose closing ``}`` is missing is reported where it was opened.
"""

from __future__ import annotations

from functools import cache
from importlib import resources

from lark import Lark, Token, Tree, UnexpectedCharacters, UnexpectedEOF, UnexpectedToken

from protocols.errors import ScriptError
from protocols.model import Location
from protocols.source import check_characters
from protocols.syntax import FateSyntax, ModuleSetSyntax, RuleSyntax, ScriptSyntax, StateExpr

_TERMINAL_WORDS = {
    "NAME": "a name",
    "STRING": "a quoted string",
    "INT": "a robot index",
    "ADDRESS": "all, others or sender",
    "NONE": "'-'",
    "LPAR": "'('",
    "RPAR": "')'",
    "COMMA": "','",
    "LBRACE": "'{'",
    "RBRACE": "'}'",
    "EQUAL": "'='",
    "COLON": "':'",
    "TILDE": "'~'",
    "$END": "end of file",
}


@cache
def _parser() -> Lark:
    grammar = resources.files("protocols").joinpath("grammar.lark").read_text(encoding="utf-8")
    return Lark(grammar, parser="lalr", lexer="contextual", propagate_positions=True)


# The keywords that begin a declaration. Inside a module set's braces they read as rule labels
# (a NAME), so a missing "}" first shows up as a keyword where a label's ":" should follow.
DECLARATION_KEYWORDS = frozenset(
    {"include", "script", "states", "initial", "terminal", "set", "send", "decision", "keep"}
    | {"drop", "moduleset", "protocol", "robots", "behaviour", "command", "on"}
)


def parse(text: str, file: str = "<script>") -> ScriptSyntax:
    """Parse script text; raise ScriptError with the location of the first syntax error."""
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark decoded as text
    check_characters(text, file)
    try:
        tree = _parser().parse(text)
    except UnexpectedInput_ as exc:
        raise (_unclosed_module_set(exc, file) or _syntax_error(exc, file)) from None
    return _Reader(file).read(tree)


UnexpectedInput_ = (UnexpectedToken, UnexpectedCharacters, UnexpectedEOF)


def _unclosed_module_set(exc: Exception, file: str) -> ScriptError | None:
    """A missing "}" of a module set, reported at its "{", or None if that is not the error.

    It is when the parser is inside a module set's braces, between rules, and has either reached
    the end of the file or just read a declaration keyword as a rule label.
    """
    if not isinstance(exc, UnexpectedToken) or exc.interactive_parser is None:
        return None
    stack = [v for v in exc.interactive_parser.parser_state.value_stack if isinstance(v, Token)]
    opened = [i for i, t in enumerate(stack) if t.type == "MODULESET"]
    if not opened or not any(t.type == "LBRACE" for t in stack[opened[-1] :]):
        return None
    name = stack[opened[-1] + 1] if len(stack) > opened[-1] + 1 else None
    brace = next(t for t in stack[opened[-1] :] if t.type == "LBRACE")
    last, expected = stack[-1], set(exc.accepts or exc.expected)
    if exc.token.type == "$END" and "RBRACE" in expected:
        where = "at the end of the file"
    elif expected == {"COLON"} and last.type == "NAME" and str(last) in DECLARATION_KEYWORDS:
        where = f"at line {last.line}, where '{last}' begins a new declaration"
    else:
        return None
    return ScriptError.at(
        Location(file, brace.line or 1, brace.column or 1),
        f"missing '}}': module set {name} opened here is still open {where}",
    )


def _syntax_error(exc: Exception, file: str) -> ScriptError:
    expected: set[str] = set()
    if isinstance(exc, UnexpectedToken):
        expected = set(exc.accepts or exc.expected)
        got = "end of file" if exc.token.type == "$END" else repr(str(exc.token))
        line, column = exc.line, exc.column
    elif isinstance(exc, UnexpectedCharacters):
        expected = set(exc.allowed or ())
        got = repr(exc.char)
        line, column = exc.line, exc.column
    else:
        expected = set(getattr(exc, "expected", ()))
        got = "end of file"
        line, column = getattr(exc, "line", 1), getattr(exc, "column", 1)
    if line is None or line < 1:
        line, column = 1, 1
    words = sorted({_TERMINAL_WORDS.get(t, _keyword(t)) for t in expected})
    message = f"unexpected {got}; expected {', '.join(words) if words else 'nothing more'}"
    return ScriptError.at(Location(file, line, column), message)


def _keyword(terminal: str) -> str:
    # lark names anonymous keyword terminals after the keyword itself, e.g. "STATES"
    return terminal.lower().replace("__anon", "?") if terminal.isupper() else terminal


class _Reader:
    def __init__(self, file: str) -> None:
        self.file = file
        self.out = ScriptSyntax(file=file)

    def loc(self, node: Token | Tree[Token]) -> Location:
        if isinstance(node, Token):
            return Location(self.file, node.line or 1, node.column or 1)
        return Location(self.file, node.meta.line, node.meta.column)

    def names(self, node: Tree[Token]) -> list[tuple[str, Location]]:
        return [(str(t), self.loc(t)) for t in node.children if isinstance(t, Token)]

    def read(self, tree: Tree[Token]) -> ScriptSyntax:
        readers = {
            "include_decl": self._include_decl,
            "script_decl": self._script_decl,
            "states_decl": self._states_decl,
            "initial_decl": self._initial_decl,
            "terminal_decl": self._terminal_decl,
            "set_decl": self._set_decl,
            "send_decl": self._send_decl,
            "decision_decl": self._decision_decl,
            "fate_decl": self._fate_decl,
            "moduleset_decl": self._moduleset_decl,
            "protocol_decl": self._protocol_decl,
            "robots_decl": self._robots_decl,
            "behaviour_decl": self._behaviour_decl,
            "command_decl": self._command_decl,
            "effect_decl": self._effect_decl,
        }
        for item in tree.children:
            if isinstance(item, Tree):
                readers[str(item.data)](item)
        return self.out

    # one method per declaration of the grammar
    def _include_decl(self, node: Tree[Token]) -> None:
        token = _token(node.children[0])
        self.out.includes.append((str(token)[1:-1], self.loc(token)))

    def _script_decl(self, node: Tree[Token]) -> None:
        tokens = [t for t in node.children if isinstance(t, Token)]
        self.out.name = str(tokens[0])
        if len(tokens) > 1:
            self.out.title = str(tokens[1])[1:-1]

    def _states_decl(self, node: Tree[Token]) -> None:
        self.out.states.extend(self.names(_tree(node.children[0])))

    def _initial_decl(self, node: Tree[Token]) -> None:
        token = _token(node.children[0])
        self.out.initial = (str(token), self.loc(token))

    def _terminal_decl(self, node: Tree[Token]) -> None:
        self.out.terminal.extend(self.names(_tree(node.children[0])))

    def _set_decl(self, node: Tree[Token]) -> None:
        name = _token(node.children[0])
        members = tuple(n for n, _ in self.names(_tree(node.children[1])))
        self.out.sets.append((str(name), members, self.loc(name)))

    def _send_decl(self, node: Tree[Token]) -> None:
        action, address = _token(node.children[0]), _token(node.children[1])
        self.out.sends.append((str(action), str(address), self.loc(action)))

    def _decision_decl(self, node: Tree[Token]) -> None:
        name = _token(node.children[0])
        parts = {str(_tree(c).data): _tree(c) for c in node.children[1:]}
        if "may_enter" in parts:
            targets = tuple(n for n, _ in self.names(_tree(parts["may_enter"].children[0])))
            self.out.decisions.append((str(name), targets, self.loc(name)))
        if "sends" in parts:
            self._emits("decision", name, parts["sends"])

    def _emits(self, what: str, name: Token, sends: Tree[Token]) -> None:
        kinds = tuple(n for n, _ in self.names(_tree(sends.children[0])))
        self.out.emits.append((what, str(name), kinds, self.loc(name)))

    def _behaviour_decl(self, node: Tree[Token]) -> None:
        name = _token(node.children[0])
        states = tuple(self.names(_tree(node.children[1])))
        self.out.behaviours.append((str(name), states, self.loc(name)))

    def _command_decl(self, node: Tree[Token]) -> None:
        words = [t for t in node.children if isinstance(t, Token)]
        kinds = tuple(n for n, _ in self.names(_tree(_tree(node.children[-1]).children[0])))
        name = " ".join(str(w) for w in words)
        self.out.emits.append(("command", name, kinds, self.loc(words[0])))

    def _effect_decl(self, node: Tree[Token]) -> None:
        self._emits("effect", _token(node.children[0]), _tree(node.children[1]))

    def _fate_decl(self, node: Tree[Token]) -> None:
        kind, event = _token(node.children[0]), _token(node.children[1])
        where = self.state_expr(_tree(node.children[2])) if len(node.children) > 2 else None
        self.out.fates.append(FateSyntax(str(event), kind == "keep", where, self.loc(kind)))

    def _moduleset_decl(self, node: Tree[Token]) -> None:
        name, module = _token(node.children[0]), _token(node.children[1])
        raises = tuple(self.names(_tree(node.children[2])))
        rules = tuple(self.rule(_tree(r)) for r in node.children[3:])
        self.out.modulesets.append(
            ModuleSetSyntax(str(name), str(module), raises, rules, self.loc(name))
        )

    def _protocol_decl(self, node: Tree[Token]) -> None:
        name = _token(node.children[0])
        parts = tuple(self.names(_tree(node.children[1])))
        self.out.protocols.append((str(name), parts, self.loc(name)))

    def _robots_decl(self, node: Tree[Token]) -> None:
        selector, protocol = _tree(node.children[0]), _token(node.children[1])
        robots = (
            None
            if selector.data == "all_robots"
            else tuple(int(t) for t in selector.children if isinstance(t, Token))
        )
        self.out.robots.append((robots, str(protocol), self.loc(protocol)))

    def state_expr(self, node: Tree[Token]) -> StateExpr:
        kind = str(node.data)
        if kind in ("one_state", "complement_name"):
            names: tuple[str, ...] = (str(_token(node.children[0])),)
        else:
            names = tuple(n for n, _ in self.names(_tree(node.children[0])))
        return StateExpr(
            names,
            complement=kind.startswith("complement"),
            braces=kind in ("state_set", "complement_set"),
            location=self.loc(node),
        )

    def rule(self, node: Tree[Token]) -> RuleSyntax:
        parts = list(node.children)
        label = None
        if isinstance(parts[0], Token):
            label = str(parts.pop(0))
        state = self.state_expr(_tree(parts[0]))
        event = _token(parts[1])
        action_node, target_node = _tree(parts[2]), _tree(parts[3])
        guard = str(_token(_tree(parts[4]).children[0])) if len(parts) > 4 else None
        action_tokens = [t for t in action_node.children if isinstance(t, Token)]
        target_token = _token(target_node.children[0])
        return RuleSyntax(
            label=label,
            state=state,
            event=str(event),
            event_location=self.loc(event),
            action=" ".join(str(t) for t in action_tokens),
            action_location=self.loc(action_tokens[0]),
            target=None if target_node.data == "stay" else str(target_token),
            target_location=self.loc(target_token),
            guard=guard,
            location=self.loc(node),
        )


def _token(node: object) -> Token:
    if not isinstance(node, Token):
        raise TypeError(f"expected a token in the parse tree, got {node!r}")
    return node


def _tree(node: object) -> Tree[Token]:
    if not isinstance(node, Tree):
        raise TypeError(f"expected a subtree in the parse tree, got {node!r}")
    return node
