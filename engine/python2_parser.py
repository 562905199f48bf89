"""fissix's parser, without its search: the same LL(1) automaton over fissix's grammar tables,
giving the same tree, token for token, node for node (python2_syntax.py parses with it).

fissix's Parser (pgen2/parse.py) finds its way for each token by looking through the arcs of the
state it is in, and through the first sets of the nonterminals they lead to; a token of Python
passes through about five nonterminals, each found by such a search, and this was the larger
part of the time a Python 2 program took to translate. The way does not depend on the tokens
before, only on (nonterminal, state, token label): here each is worked out the first time it is
met, exactly as fissix works it out, and kept for the grammar. The prefixes, lines and columns
of the leaves, the collapsing of one-child nodes (pytree.convert), `used_names` and the errors
(ParseError with fissix's messages, the tokenizer's own) are fissix's Driver.parse_tokens and
Parser's.
"""

from __future__ import annotations

import functools
import io

from fissix import pytree
from fissix.pgen2 import grammar as pgen_grammar
from fissix.pgen2 import parse, token, tokenize

_SHIFT, _PUSH, _POP, _STUCK = 0, 1, 2, 3


class _State(dict):
    """One state of one nonterminal: its steps by token label, each worked out when first met."""

    def __init__(self, parser: "Parser", symbol: int, state: int, final: bool):
        super().__init__()
        self.parser, self.symbol, self.state = parser, symbol, state
        self.final = final        # its only arc is "accept": the nonterminal ends here, at once

    def __missing__(self, ilabel: int) -> tuple:
        step = self[ilabel] = self.parser._step(self.symbol, self.state, ilabel)
        return step


class Parser:
    """Parses token streams with one fissix grammar; reusable, not reentrant across threads."""

    def __init__(self, grammar: pgen_grammar.Grammar):
        self.grammar = grammar
        self._states: dict[tuple[int, int], _State] = {}

    def _state(self, symbol: int, state: int) -> _State:
        found = self._states.get((symbol, state))
        if found is None:
            states, _ = self.grammar.dfas[symbol]
            found = self._states[symbol, state] = _State(self, symbol, state, states[state] == [(0, state)])
        return found

    def _step(self, symbol: int, state: int, ilabel: int) -> tuple:
        """What fissix's Parser.addtoken does with label `ilabel` in `state` of `symbol`: shift it
        (to a new state), push nonterminals until one shifts it, pop, or fail.

        A push is all the pushes the token goes through at once: (_PUSH, the state this
        nonterminal goes on in after them, the states each pushed one but the last goes on in,
        the state the last is in once it has shifted the token). A pushed nonterminal's first
        state never pops or fails on a token of its first set: it shifts it or pushes again."""
        grammar = self.grammar
        states, _ = grammar.dfas[symbol]
        arcs = states[state]
        for i, new_state in arcs:
            t = grammar.labels[i][0]
            if ilabel == i:
                return (_SHIFT, self._state(symbol, new_state))
            if t >= 256 and ilabel in grammar.dfas[t][1]:
                inner = self._state(t, 0)[ilabel]
                if inner[0] == _SHIFT:
                    return (_PUSH, self._state(symbol, new_state), (), inner[1])
                assert inner[0] == _PUSH, inner
                return (_PUSH, self._state(symbol, new_state), (inner[1], *inner[2]), inner[3])
        return (_POP,) if (0, state) in arcs else (_STUCK,)

    def parse_string(self, text: str):
        """The fissix tree of `text` (fissix's Driver.parse_string)."""
        return self.parse_tokens(tokenize.generate_tokens(io.StringIO(text).readline))

    def parse_tokens(self, tokens):
        """The fissix tree of a token stream (fissix's Driver.parse_tokens)."""
        grammar = self.grammar
        keywords, labels_of, opmap = grammar.keywords, grammar.tokens, pgen_grammar.opmap
        Leaf, Node, new = pytree.Leaf, pytree.Node, object.__new__
        COMMENT, NL, OP, NAME = tokenize.COMMENT, tokenize.NL, token.OP, token.NAME
        stack = [[self._state(grammar.start, 0), []]]      # entries: [state, children]
        used_names = set()
        root = None
        lineno, column = 1, 0
        type_ = value = start = None
        prefix = ""
        for type_, value, start, end, line_text in tokens:
            if start != (lineno, column):
                assert (lineno, column) <= start, ((lineno, column), start)
                s_lineno, s_column = start
                if lineno < s_lineno:
                    prefix += "\n" * (s_lineno - lineno)
                    lineno = s_lineno
                    column = 0
                if column < s_column:
                    prefix += line_text[column:s_column]
                    column = s_column
            if type_ == COMMENT or type_ == NL:
                prefix += value
                lineno, column = end
                if value.endswith("\n"):
                    lineno += 1
                    column = 0
                continue
            if type_ == OP:
                type_ = opmap[value]
            context = (prefix, start)
            ilabel = None
            if type_ == NAME:
                used_names.add(value)
                ilabel = keywords.get(value)
            if ilabel is None:
                ilabel = labels_of.get(type_)
                if ilabel is None:
                    raise parse.ParseError("bad token", type_, value, context)
            leaf = new(Leaf)            # Leaf(type_, value, context), without its call
            leaf._prefix, leaf.lineno, leaf.column, leaf.type, leaf.value, leaf.fixers_applied = (
                prefix, start[0], start[1], type_, value, [])
            while True:
                top = stack[-1]
                step = top[0][ilabel]
                kind = step[0]
                if kind == _SHIFT:
                    top[1].append(leaf)
                    state = top[0] = step[1]
                elif kind == _PUSH:
                    top[0] = step[1]
                    for after in step[2]:
                        stack.append([after, []])
                    state = step[3]
                    top = [state, [leaf]]
                    stack.append(top)
                elif kind == _POP:
                    stack.pop()
                    children = top[1]
                    if len(children) == 1:
                        node = children[0]
                    else:                   # Node(symbol, children), without its call
                        node = new(Node)
                        node.type, node.children, node.fixers_applied = top[0].symbol, children, None
                        for child in children:
                            child.parent = node
                    if not stack:
                        raise parse.ParseError("too much input", type_, value, context)
                    stack[-1][1].append(node)
                    continue
                else:
                    raise parse.ParseError("bad input", type_, value, context)
                while state.final:                      # pop what this token completes
                    stack.pop()
                    children = top[1]
                    if len(children) == 1:
                        node = children[0]
                    else:
                        node = new(Node)
                        node.type, node.children, node.fixers_applied = state.symbol, children, None
                        for child in children:
                            child.parent = node
                    if not stack:
                        root = node
                        break
                    top = stack[-1]
                    top[1].append(node)
                    state = top[0]
                break
            if root is not None:
                root.used_names = used_names
                return root
            prefix = ""
            lineno, column = end
            if value.endswith("\n"):
                lineno += 1
                column = 0
        raise parse.ParseError("incomplete input", type_, value, (prefix, start))


@functools.lru_cache(maxsize=4)
def parser(grammar: pgen_grammar.Grammar) -> Parser:
    """The Parser of a grammar (one per grammar, so that what it works out is kept)."""
    return Parser(grammar)
