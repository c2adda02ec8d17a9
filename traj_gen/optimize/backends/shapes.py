"""Structural keys of constraint rows: which rows are the same function of other leaves.

One walk over the constraint bodies (done by :meth:`ModelIndex.build`, which needs a walk
over every body anyway) splits the rows into *groups* and gives each group a *key*:

* a group is a run of consecutive rows of one Constraint component that share Pyomo
  sub-expressions (the EOM rows of one collocation point share the generated code's common
  sub-expressions); a row sharing nothing with its predecessor starts a new group;
* the key is the pre-order token stream of the group's expression DAG: node types and
  arities, unary function names, strictness of relations, every numeric constant and
  immutable Param value, plus the pattern of repeated leaves and of shared sub-expressions
  (numbered from the group's start). Leaves are variables (fixed or not) and mutable
  Params; which of them are fixed is *not* part of the key.

Two groups with equal keys compute the same function of their leaves (in first-appearance
order), so a converter may build that function once (templated_converter).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import pyomo.environ as pe
from pyomo.common.numeric_types import native_numeric_types
from pyomo.core import expr as pex

# Placeholders in a key's token stream; the leaf / shared-node numbers go to side lists.
_LEAF = "L"
_REF = "R"
# What a class of node is, cached per class: an expression node (with or without extra
# data), a variable, a Param (mutable or not: per object), or a constant.
_EXPR, _EXPR_EXTRA, _VAR, _PARAM, _CONST = range(5)


def _extra_token(node: Any) -> Any:
    """What a node carries besides its type and arguments (None if nothing)."""
    if isinstance(node, pex.UnaryFunctionExpression):
        return node.getname()
    if isinstance(node, pex.RangedExpression):
        return tuple(node._strict)
    if isinstance(node, pex.InequalityExpression):
        return node.strict
    return None


def _kind_of(node: Any) -> int:
    if node.is_expression_type():
        return _EXPR_EXTRA if _extra_token(node) is not None else _EXPR
    if node.is_variable_type():
        return _VAR
    if node.is_parameter_type():
        return _PARAM
    return _CONST


@dataclass
class RowGroup:
    """Consecutive rows (positions in the list walked) of one component that share
    sub-expressions; their leaves in first-appearance order; the structural key (None:
    never to be matched with another group)."""

    rows: list[int]
    leaves: list
    key: tuple | None


@dataclass
class _OpenGroup:
    """A group while it is being walked. Node and leaf numbers count from the group start,
    so two groups of the same shape give equal keys."""

    component: Any
    rows: list[int] = field(default_factory=list)
    # per row: where its tokens, leaf refs, node refs, nodes and new leaves start
    row_marks: list[tuple[int, int, int, int, int]] = field(default_factory=list)
    tokens: list = field(default_factory=list)
    leaf_refs: list[int] = field(default_factory=list)
    node_refs: list[int] = field(default_factory=list)
    nodes: list = field(default_factory=list)  # keeps temporaries alive: no recycled ids
    memo: dict[int, int] = field(default_factory=dict)
    leaves: list = field(default_factory=list)
    leaf_pos: dict[int, int] = field(default_factory=dict)

    def close(self) -> RowGroup:
        key = (len(self.rows), tuple(self.tokens), tuple(self.leaf_refs),
               tuple(self.node_refs))
        return RowGroup(self.rows, self.leaves, key)


@dataclass
class RowWalk:
    """What :func:`walk_rows` found: the groups, and per row whether its body holds an
    unfixed variable (None: only inside sub-expressions of earlier rows, not looked at)."""

    groups: list[RowGroup]
    has_free_var: list[bool | None]


class _Walker:
    def __init__(self) -> None:
        self._kind: dict[type, int] = {}

    def walk_row(self, grp: _OpenGroup, row: int, body: Any) -> tuple[bool, bool]:
        """Append ``body`` to ``grp``: (reused a node of an earlier row, met a free var)."""
        tokens, leaf_refs, node_refs = grp.tokens, grp.leaf_refs, grp.node_refs
        memo, nodes, leaves, leaf_pos = grp.memo, grp.nodes, grp.leaves, grp.leaf_pos
        kinds = self._kind
        first_node = len(nodes)
        grp.row_marks.append((len(tokens), len(leaf_refs), len(node_refs), first_node,
                              len(leaves)))
        grp.rows.append(row)
        shared = free = False
        stack = [body]
        pop, push, emit = stack.pop, stack.extend, tokens.append
        while stack:
            node = pop()
            cls = node.__class__
            if cls in native_numeric_types:
                emit(float(node))
                continue
            kind = kinds.get(cls)
            if kind is None:
                kind = kinds[cls] = _kind_of(node)
            if kind <= _EXPR_EXTRA:
                nid = id(node)
                k = memo.get(nid)
                if k is not None:
                    emit(_REF)
                    node_refs.append(k)
                    shared = shared or k < first_node
                    continue
                memo[nid] = len(nodes)
                nodes.append(node)
                args = node.args
                emit(cls)
                emit(len(args))
                if kind == _EXPR_EXTRA:
                    emit(_extra_token(node))
                push(reversed(args))
            elif kind == _VAR or (kind == _PARAM and not node.is_constant()):
                nid = id(node)
                k = leaf_pos.get(nid)
                if k is None:
                    k = leaf_pos[nid] = len(leaves)
                    leaves.append(node)
                emit(_LEAF)
                leaf_refs.append(k)
                free = free or (kind == _VAR and not node.fixed)
            else:  # immutable Param, NumericConstant: its value is part of the shape
                emit(float(pe.value(node)))
        return shared, free

    @staticmethod
    def split_last(grp: _OpenGroup) -> _OpenGroup:
        """Move the last row of ``grp`` into a group of its own, renumbering its leaves and
        nodes from zero (it shared no node, so its tokens need no other change). ``grp``
        must be closed next: its memo still names the moved row's nodes."""
        t0, l0, r0, n0, v0 = grp.row_marks.pop()
        new = _OpenGroup(grp.component, rows=[grp.rows.pop()],
                         row_marks=[(0, 0, 0, 0, 0)], tokens=grp.tokens[t0:],
                         node_refs=[k - n0 for k in grp.node_refs[r0:]],
                         nodes=grp.nodes[n0:])
        renumber: dict[int, int] = {}
        for k in grp.leaf_refs[l0:]:
            j = renumber.get(k)
            if j is None:
                j = renumber[k] = len(new.leaves)
                new.leaves.append(grp.leaves[k])
            new.leaf_refs.append(j)
        new.leaf_pos = {id(v): j for j, v in enumerate(new.leaves)}
        new.memo = {id(nd): j for j, nd in enumerate(new.nodes)}
        # The old group is closed next: only what its key and leaves read is trimmed.
        del grp.tokens[t0:], grp.leaf_refs[l0:], grp.node_refs[r0:], grp.nodes[n0:]
        del grp.leaves[v0:]
        return new


def walk_rows(constraints: list) -> RowWalk:
    """Walk the bodies of ``constraints`` (ConstraintData, in order) once."""
    walker = _Walker()
    groups: list[RowGroup] = []
    has_free: list[bool | None] = []
    grp: _OpenGroup | None = None
    for row, con in enumerate(constraints):
        comp = con.parent_component()
        if grp is None or grp.component is not comp:
            if grp is not None:
                groups.append(grp.close())
            grp = _OpenGroup(comp)
            shared, free = walker.walk_row(grp, row, con.body)
        else:
            shared, free = walker.walk_row(grp, row, con.body)
            if not shared:
                new = walker.split_last(grp)
                groups.append(grp.close())
                grp = new
        has_free.append(True if free else (None if shared else False))
    if grp is not None:
        groups.append(grp.close())
    return RowWalk(groups, has_free)


def leaves_of(expr: Any) -> list:
    """The leaves (variables, mutable Params) of one expression, in first-appearance order."""
    grp = _OpenGroup(None)
    _Walker().walk_row(grp, 0, expr)
    return grp.leaves
