"""How the trial loops inline their pieces: level by level, pruning the branches their constants rule out.

Numba's own inliner (``InlineInlinables``) expands each ``inline="always"``
piece fully, on its own, before it copies it into its caller: a piece that
branches on an argument (the rule's code, whether the rule has memory,
whether a set takes several words) brings *every* branch's sub-pieces along,
and only the caller's later branch pruning drops them, after they were
copied. Compiling one loop specialisation that way took about 25 s, most of
it copying pieces that the loop's own constants rule out.

:class:`PrunedInlining` compiles a loop with Numba's pipeline, with one pass
changed: it inlines one level of pieces at a time (each callee unexpanded,
its own calls left for the next level), and between levels prunes the
branches whose condition is now a constant (Numba's ``dead_branch_prune``)
and drops the blocks no longer reached. A piece called only in a branch
that the loop's constants rule out is never copied, so each specialisation
holds, and compiles, only its own rule's work. The generated code is the
same program: inlining and pruning change no operation that runs, so the
outcomes are bit for bit those of Numba's own pipeline (the pinned outcomes
and the twin tests check it).

This leans on the internals of the pinned Numba (``pyproject.toml``).
"""

from __future__ import annotations

from numba.core import ir, postproc
from numba.core.analysis import compute_cfg_from_blocks, dead_branch_prune
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, PassManager, register_pass
from numba.core.cpu import InlineOptions
from numba.core.inline_closurecall import InlineWorker, callee_ir_validator
from numba.core.ir_utils import (
    build_definitions,
    get_definition,
    guard,
    resolve_func_from_module,
    simplify_CFG,
)
from numba.core.untyped_passes import InlineInlinables


def _without_inlining(state, name="untyped"):
    """Numba's untyped pipeline without its inliner: a callee arrives unexpanded."""
    pm = PassManager(name)
    pm.passes.extend(p for p in DefaultPassBuilder.define_untyped_pipeline(state, name).passes
                     if p[0] is not InlineInlinables)
    pm.finalize()
    return pm


def _inlinable(func_ir, expr):
    """The Python function of an ``inline="always"`` call, or None."""
    to_inline = guard(get_definition, func_ir, expr.func)
    if to_inline is None or getattr(to_inline, "op", None) == "make_function":
        return None
    if getattr(to_inline, "op", None) == "getattr":
        value = guard(resolve_func_from_module, func_ir, to_inline)
    else:
        value = getattr(to_inline, "value", None)
    options = getattr(value, "targetoptions", None)
    if not options or options.get("inline") is None:
        return None
    inline = InlineOptions(options["inline"])
    if not inline.is_always_inline:
        return None
    return value.py_func


def _items(func_ir, var):
    """The items of the tuple ``var`` holds, as their variables or constants, where the IR says them; else None."""
    found = guard(get_definition, func_ir, var)
    if isinstance(found, ir.Const) and isinstance(found.value, tuple):
        return [ir.Const(v, found.loc) for v in found.value]
    if not isinstance(found, ir.Expr):
        return None
    if found.op == "build_tuple":
        return list(found.items)
    if found.op == "exhaust_iter":
        return _items(func_ir, found.value)
    if found.op == "static_getitem" and isinstance(found.index, slice):
        items = _items(func_ir, found.value)
        return None if items is None else items[found.index]
    return None


def _fold_unpacked_constants(func_ir):
    """Give a name unpacked from a tuple of constants (``a, b = piece()``) the constant itself.

    Numba's branch pruning sees a constant only where a name is assigned one;
    an item of a tuple that an inlined piece returns (:func:`._imperfect.perfect`)
    is a ``static_getitem`` of it. Each such item that is a constant, a global
    or a closure's variable becomes that value, so the branches on it are pruned
    as those on a literal. The value is the same, so is every operation.
    """
    for block in func_ir.blocks.values():
        for instr in block.body:
            expr = instr.value if isinstance(instr, ir.Assign) else None
            if not (isinstance(expr, ir.Expr) and expr.op == "static_getitem" and isinstance(expr.index, int)):
                continue
            items = _items(func_ir, expr.value)
            if items is None or not -len(items) <= expr.index < len(items):
                continue
            item = items[expr.index]
            value = item if isinstance(item, ir.Const) else guard(get_definition, func_ir, item)
            if isinstance(value, ir.Const):
                instr.value = ir.Const(value.value, expr.loc)
            elif isinstance(value, ir.Global):
                instr.value = ir.Global(value.name, value.value, expr.loc)
            elif isinstance(value, ir.FreeVar):
                instr.value = ir.FreeVar(value.index, value.name, value.value, expr.loc)


def _prune(state):
    """Prune the branches whose condition is a constant, drop the blocks no longer reached."""
    func_ir = state.func_ir
    while True:
        func_ir._definitions = build_definitions(func_ir.blocks)
        _fold_unpacked_constants(func_ir)
        func_ir._definitions = build_definitions(func_ir.blocks)
        dead_branch_prune(func_ir, state.args)
        dead = compute_cfg_from_blocks(func_ir.blocks).dead_nodes()
        if not dead:
            break
        for label in dead:
            del func_ir.blocks[label]
    func_ir._definitions = build_definitions(func_ir.blocks)


@register_pass(mutates_CFG=True, analysis_only=False)
class InlinePruned(FunctionPass):
    """Inline ``inline="always"`` pieces one level at a time, pruning between levels."""

    _name = "weaverbots_inline_pruned"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        worker = InlineWorker(state.typingctx, state.targetctx, state.locals, state.pipeline, state.flags,
                              validator=callee_ir_validator)
        worker._compiler_pipeline = _without_inlining
        func_ir = state.func_ir
        modified = False
        level = list(func_ir.blocks)
        while level:
            _prune(state)
            work = [label for label in level if label in func_ir.blocks]
            level = []
            while work:
                label = work.pop()
                block = func_ir.blocks[label]
                for i, instr in enumerate(block.body):
                    if not (isinstance(instr, ir.Assign) and isinstance(instr.value, ir.Expr)
                            and instr.value.op == "call"):
                        continue
                    pyfunc = _inlinable(func_ir, instr.value)
                    if pyfunc is None:
                        continue
                    new_blocks = worker.inline_function(func_ir, block, i, pyfunc)[3]
                    work.append(new_blocks[0][0])  # the rest of this block: this level
                    level.extend(lbl for lbl, _ in new_blocks[1:])  # the callee's: the next
                    modified = True
                    break
        if modified:
            _prune(state)
            post_proc = postproc.PostProcessor(func_ir)
            post_proc.run()
            func_ir.blocks = simplify_CFG(func_ir.blocks)
        return modified


class PrunedInlining(CompilerBase):
    """Numba's nopython pipeline with :class:`InlinePruned` in place of its inliner."""

    #: Whether the function's array arguments are declared not to alias (LLVM's
    #: ``noalias``, Numba's ``noalias`` flag): see :class:`DistinctArrays`.
    noalias = False

    def define_pipelines(self):
        if self.noalias:
            self.state.flags.noalias = True
        default = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm = PassManager("weaverbots")
        pm.passes.extend((InlinePruned, "inline pieces, pruning") if p[0] is InlineInlinables else p
                         for p in default.passes)
        pm.finalize()
        return [pm]


class DistinctArrays(PrunedInlining):
    """:class:`PrunedInlining` for a function whose array arguments never share memory.

    With ``noalias``, LLVM may keep a value loaded from one array in a register
    across a store to another (the loop's queues, its objects' counts and the
    robots' targets are all arrays), where it must otherwise load it again. It
    changes no operation's result, only when memory is read: the same program,
    provided that no two arrays the function gets overlap and that it hands no
    array to code that keeps it. Only the built-in rules' loops are compiled so
    (:func:`weaverbots.engines._compile._loop` says why that holds for them).
    """

    noalias = True
