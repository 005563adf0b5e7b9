"""Where the MJX pipeline's step time goes: `gaitlab bench profile`.

`bench step` times the whole rollout step (c) against raw MJX (a); this traces one call of the
same compiled function (c) with jax.profiler and sums its kernels' time by the part of
`rollout.step` they come from (rollout.STEP_SCOPES: controller, push, physics, failure,
statistics, freeze; `other` for the scan around them and what carries no scope).

A kernel is attributed by its HLO instruction's `op_name` (JAX's name stack, with the named
scopes in it) in the compiled module's text; a fusion carries its root's (or, with none, counts
for the scope most of its fused instructions have), so a fusion that XLA built from two parts
counts for one. Loops and conditionals are not kernels: their bodies' are
counted instead (on a CPU the trace also holds an event for the whole loop). Times are the
trace's kernel durations (device kernels on a GPU, the runtime's thunks on a CPU), summed over
the call; `kernel_s` below `wall_s` is time between kernels (launches, the host; on a CPU
independent kernels may also run at once, on two threads, and sum to more than the wall time).

Within the scopes, `sources` sums kernels by where in gaitlab (or MJX) they come from: the
outermost two frames (`--source-depth`) of the call path in the module's stack frame tables
below the benchmarked function, e.g. the controller's
"humanoid/controller.py:tick:528 > core/polygon.py:project" (Eq. 10's ZMP projected onto the support
polygon). Kernels XLA made itself (copies, loop bookkeeping) have no source ("").
"""

import collections
import gzip
import json
import pathlib
import re
import tempfile
import time

import jax

from gaitlab.bench import step as bench_step
from gaitlab.sim.mjx import rollout as mjx_rollout

OTHER = "other"
UNATTRIBUTED = "unattributed"  # a device's kernel that no HLO instruction of the module names
TOP_KERNELS = 40  # the row keeps the kernels with the most time
# Instructions whose trace events enclose other kernels' (on a CPU) or are none (a GPU's loops).
CONTAINERS = frozenset(
    {
        "while",
        "conditional",
        "call",
        "tuple",
        "get-tuple-element",
        "parameter",
        "constant",
        "bitcast",
    }
)
_COMPUTATION = re.compile(r"^\s*(?:ENTRY\s+)?%?([\w.\-]+)\s.*->.*\{\s*$")
_INSTRUCTION = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=\s*(.*)$")
_OPCODE = re.compile(r"(?:^|[\s}\]])([a-z][a-z0-9\-]*)\(")
_OP_NAME = re.compile(r'op_name="([^"]*)"')
_CALLS = re.compile(r"calls=%?([\w.\-]+)")
_FRAME = re.compile(r"stack_frame_id=(\d+)")
_FIELDS = re.compile(r"(\w+)=(\d+)")
# A kernel's source path runs from the benchmarked function's body in ROOT_FILE (its callers
# left out) to the kernel's line; frames in PASS_FILES, decorators' and the rollout step's,
# whose parts the scopes already name (unless the path ends there), are left out of it.
ROOT_FILE = "bench/step.py"
PASS_FILES = frozenset({"core/batch_cond.py"})
DECORATOR = ".<locals>.wrapper"  # a decorator's wrapper (MJX's named_scope): left out too
STEP_FRAME = ("mjx/rollout.py", "step")
SOURCE_DEPTH = 2  # a kernel's source: the outermost frames of its path, this many
TOP_SOURCES = 40


def _instructions(hlo_text: str):
    """(computation, instruction name, the rest of its line) of every instruction of an HLO
    module's text, in order (computation None before the first)."""
    computation = None
    for line in hlo_text.splitlines():
        if line.lstrip().startswith(("HloModule", "//")):
            continue
        header = _COMPUTATION.match(line)
        if header and " = " not in line:
            computation = header.group(1)
            continue
        m = _INSTRUCTION.match(line)
        if m:
            yield computation, m.group(1), m.group(2)


def hlo_instructions(hlo_text: str) -> dict[str, tuple[str, tuple[str, ...]]]:
    """{instruction name: (opcode, op_names)} of an HLO module's text, every computation's
    instructions (names are unique in a module): op_names is the instruction's own op_name,
    or where it has none those of the computation it calls (a fusion's instructions)."""
    own, calls, members = {}, {}, collections.defaultdict(list)
    for computation, name, rest in _instructions(hlo_text):
        opcode, op_name, called = _OPCODE.search(rest), _OP_NAME.search(rest), _CALLS.search(rest)
        own[name] = (opcode.group(1) if opcode else "", op_name.group(1) if op_name else "")
        if called:
            calls[name] = called.group(1)
        if op_name and computation is not None:
            members[computation].append(op_name.group(1))
    out = {
        name: (opcode, (op_name,) if op_name else tuple(members.get(calls.get(name), ())))
        for name, (opcode, op_name) in own.items()
    }
    return _with_aliases(out, calls)


def _with_aliases(out: dict, calls: dict) -> dict:
    """out ({instruction: value}) with each value also under the names a GPU kernel may carry:
    its fusion's computation's, or the instruction's with "." and "-" as "_"."""
    aliases = {computation: name for name, computation in calls.items()}
    aliases.update({re.sub(r"[.\-]", "_", name): name for name in out})
    return {**{a: out[name] for a, name in aliases.items() if a not in out}, **out}


def _frame_tables(hlo_text: str):
    """({location id: (file, function, line)}, {frame id: (location id, parent frame id)}) of
    the module text's FileNames / FunctionNames / FileLocations / StackFrames tables. The text
    prints a frame's parent_frame_id one above the parent's id (1: none), so parents here are
    ids, 0 for none (read off the module's paths, each running up to the caller's module)."""
    tables, section = collections.defaultdict(dict), None
    for line in hlo_text.splitlines():
        if line in ("FileNames", "FunctionNames", "FileLocations", "StackFrames"):
            section = line
        elif not line.strip() or section is None or not line[0].isdigit():
            section = None
        else:
            key, rest = line.split(" ", 1)
            tables[section][int(key)] = rest.strip()
    if not tables["StackFrames"]:
        return {}, {}
    files = {
        k: "/".join(pathlib.PurePath(v.strip('"')).parts[-2:])
        for k, v in tables["FileNames"].items()
    }
    functions = {k: v.strip('"') for k, v in tables["FunctionNames"].items()}
    locations = {}
    for k, v in tables["FileLocations"].items():
        f = dict(_FIELDS.findall(v))
        locations[k] = (
            files[int(f["file_name_id"])],
            functions[int(f["function_name_id"])],
            int(f["line"]),
        )
    frames = {}
    for k, v in tables["StackFrames"].items():
        f = dict(_FIELDS.findall(v))
        frames[k] = (int(f["file_location_id"]), int(f.get("parent_frame_id", 0)) - 1)
    return locations, frames


def _source_path(frame, locations, frames) -> tuple[str, ...]:
    """The call path ("file.py:function:line", outermost first) of a stack frame, inside the
    benchmarked function (the frames from the innermost one in ROOT_FILE out left out), without
    PASS_FILES' frames, decorators' and rollout.step's (unless the path ends there)."""
    path, seen = [], set()
    while frame > 0 and frame in frames and frame not in seen:
        seen.add(frame)
        location, frame = frames[frame]
        file, function, line = locations[location]
        if file == ROOT_FILE:
            break
        if (
            file not in PASS_FILES
            and not function.endswith(DECORATOR)
            and ((file, function) != STEP_FRAME or not path)
        ):
            path.append(f"{file}:{function}:{line}")
    return tuple(reversed(path))


def hlo_sources(hlo_text: str) -> dict[str, tuple[str, ...]]:
    """{instruction name: its source path} (`_source_path`) from the module's stack frames:
    an instruction's own, or where that is empty (it names only the benchmark's body), the most
    common path of the computation it calls (a fusion's instructions). Empty when the text
    has no stack frame tables."""
    locations, frames = _frame_tables(hlo_text)
    if not frames:
        return {}
    own, calls, members = {}, {}, collections.defaultdict(list)
    for computation, name, rest in _instructions(hlo_text):
        frame, called = _FRAME.search(rest), _CALLS.search(rest)
        path = _source_path(int(frame.group(1)), locations, frames) if frame else ()
        own[name] = path
        if called:
            calls[name] = called.group(1)
        if path and computation is not None:
            members[computation].append(path)
    out = {}
    for name, path in own.items():
        fused = members.get(calls.get(name))
        out[name] = path or (collections.Counter(fused).most_common(1)[0][0] if fused else ())
    return _with_aliases(out, calls)


def source_key(path: tuple[str, ...], depth: int = SOURCE_DEPTH) -> str:
    """A kernel's source for the breakdown: its path's outermost `depth` frames, the last as
    file.py:function (the kernel lies somewhere in it), the others with the line that calls
    the next, e.g. "humanoid/controller.py:tick:519 > humanoid/controller.py:_decide"; "" for
    none."""
    head = list(path[:depth])
    if head:
        head[-1] = head[-1].rsplit(":", 1)[0]
    return " > ".join(head)


def scope_of(op_names, scopes=mjx_rollout.STEP_SCOPES) -> str:
    """The scope most of the JAX name stacks `op_names` lie in (the first of `scopes` that is a
    component of each), else OTHER."""
    votes = collections.Counter()
    for op_name in op_names:
        votes[next((part for part in op_name.split("/") if part in scopes), OTHER)] += 1
    return votes.most_common(1)[0][0] if votes else OTHER


def kernels(trace_events, instructions, scopes=mjx_rollout.STEP_SCOPES, sources=None) -> list[dict]:
    """[{op, scope, path, seconds, calls}] of the trace's kernel events (complete events
    naming an HLO op of `instructions` in their args, else by their own name; containers left
    out; path: the op's source path in `sources`, hlo_sources' map, () for none),
    most time first. From a device's process where the trace has one (a GPU's kernels, not the
    host's launches; there a kernel no instruction names, e.g. one of a command buffer, counts
    as UNATTRIBUTED under its own name), else from the process with the most kernel time."""
    names = {
        e.get("pid"): str((e.get("args") or {}).get("name", ""))
        for e in trace_events
        if e.get("ph") == "M" and e.get("name") == "process_name"
    }
    devices = {pid for pid, name in names.items() if "gpu" in name.lower()}
    per_process = collections.defaultdict(collections.Counter)
    calls = collections.defaultdict(collections.Counter)
    scope = {}
    for e in trace_events:
        if e.get("ph") != "X":
            continue
        pid = e.get("pid")
        op = (e.get("args") or {}).get("hlo_op", e.get("name"))
        if op in instructions:
            if instructions[op][0] in CONTAINERS:
                continue
            scope[op] = scope_of(instructions[op][1], scopes)
        elif pid in devices:
            op = str(e.get("name"))
            scope.setdefault(op, UNATTRIBUTED)
        else:
            continue
        per_process[pid][op] += float(e["dur"]) * 1e-6
        calls[pid][op] += 1
    if not per_process:
        return []
    pid = max(
        devices & per_process.keys() or per_process, key=lambda k: sum(per_process[k].values())
    )
    sources = sources or {}
    return [
        {
            "op": op,
            "scope": scope[op],
            "path": sources.get(op, ()),
            "seconds": seconds,
            "calls": calls[pid][op],
        }
        for op, seconds in per_process[pid].most_common()
    ]


def by_scope(found) -> collections.Counter:
    """{scope: seconds} summed over a `kernels` list, most time first."""
    out = collections.Counter()
    for k in found:
        out[k["scope"]] += k["seconds"]
    return out


def calls_by_scope(found) -> collections.Counter:
    """{scope: kernel launches} summed over a `kernels` list."""
    out = collections.Counter()
    for k in found:
        out[k["scope"]] += k["calls"]
    return out


def by_source(found, n_steps: int, kernel_s: float, depth: int = SOURCE_DEPTH) -> list[dict]:
    """[{scope, source, seconds, share, kernels_per_step}] of a `kernels` list summed by scope
    and source (`source_key` of the path, `depth` frames), most time first (share of
    kernel_s)."""
    seconds, calls = collections.Counter(), collections.Counter()
    for k in found:
        key = k["scope"], source_key(k["path"], depth)
        seconds[key] += k["seconds"]
        calls[key] += k["calls"]
    return [
        {
            "scope": scope,
            "source": source,
            "seconds": s,
            "share": s / kernel_s,
            "kernels_per_step": calls[scope, source] / n_steps,
        }
        for (scope, source), s in seconds.most_common()
    ]


def _trace_events(log_dir: pathlib.Path) -> list:
    paths = sorted(log_dir.glob("plugins/profile/*/*.trace.json.gz"))
    if not paths:
        raise RuntimeError(f"bench profile: jax.profiler wrote no trace under {log_dir}")
    with gzip.open(paths[-1]) as f:
        doc = json.load(f)
    return doc["traceEvents"] if isinstance(doc, dict) else doc


def traced_kernels(compiled, args, scopes=mjx_rollout.STEP_SCOPES) -> tuple[list[dict], float]:
    """(`kernels` of one call compiled(*args), traced; its wall seconds)."""
    text = compiled.as_text()
    instructions, sources = hlo_instructions(text), hlo_sources(text)
    with tempfile.TemporaryDirectory(prefix="gaitlab-profile-") as log_dir:
        jax.profiler.start_trace(log_dir, create_perfetto_trace=True)
        try:
            t0 = time.perf_counter()
            jax.block_until_ready(compiled(*args))
            wall_s = time.perf_counter() - t0
        finally:
            jax.profiler.stop_trace()
        found = kernels(_trace_events(pathlib.Path(log_dir)), instructions, scopes, sources)
    if not found:
        raise RuntimeError(
            "bench profile: the trace holds no kernel event of the compiled "
            "module (on a CPU, XLA_FLAGS needs --xla_cpu_enable_xprof_traceme"
            "=true before JAX starts; the CLI sets it)"
        )
    return found, wall_s


def _timed_and_traced(fn, args, repeats):
    """(kernels, wall_s, traced_s) of jitted fn(*args): the median wall time of `repeats` calls,
    then one call traced."""
    compiled = fn.lower(*args).compile()
    wall_s, _ = bench_step.time_compiled(compiled, args, repeats)
    found, traced_s = traced_kernels(compiled, args)
    return found, wall_s, traced_s


def profile(
    c: bench_step.Config,
    n_steps: int = bench_step.N_STEPS,
    repeats: int = 3,
    source_depth: int = SOURCE_DEPTH,
) -> dict:
    """One row: the pipeline function (c) of `bench step` for configuration c, timed as there
    (median of `repeats` calls, wall_s [s]; wall_per_env_step_s) and traced once (traced_s):
    kernel seconds, share and launches per scope, and per source (`by_source`, paths
    `source_depth` frames deep; the TOP_SOURCES with the most time). Raw MJX (a) along the
    same trajectory is timed and traced too (`raw`: its kernel seconds and launches against
    the pipeline's physics scope say whether physics itself costs more inside the pipeline,
    and the launches per step what the pipeline's extra kernels cost between them). Tracing
    slows the call (on a CPU several fold, each kernel paying a fixed cost, so small kernels
    weigh more); the shares are of the traced kernel time."""
    fns = bench_step.functions(c, n_steps)
    found, wall_s, traced_s = _timed_and_traced(*fns["pipe"], repeats)
    raw, raw_wall_s, raw_traced_s = _timed_and_traced(*fns["raw"], repeats)
    seconds, calls = by_scope(found), calls_by_scope(found)
    kernel_s = sum(seconds.values())
    env_steps = c.batch * n_steps
    return dict(
        batch=c.batch,
        stones=c.stones,
        solver_iterations=c.solver_iterations,
        ls_iterations=c.ls_iterations,
        contact_cap=c.contact_cap,
        strategy=c.strategy,
        controller=dict(c.controller),
        n_steps=n_steps,
        wall_s=wall_s,
        wall_per_env_step_s=wall_s / env_steps,
        traced_s=traced_s,
        kernel_s=kernel_s,
        kernels_per_step=sum(calls.values()) / n_steps,
        scopes={
            name: {"seconds": s, "share": s / kernel_s, "kernels_per_step": calls[name] / n_steps}
            for name, s in seconds.most_common()
        },
        raw=dict(
            wall_s=raw_wall_s,
            wall_per_env_step_s=raw_wall_s / env_steps,
            traced_s=raw_traced_s,
            kernel_s=sum(k["seconds"] for k in raw),
            kernels_per_step=sum(k["calls"] for k in raw) / n_steps,
        ),
        source_depth=source_depth,
        sources=by_source(found, n_steps, kernel_s, source_depth)[:TOP_SOURCES],
        top_kernels=found[:TOP_KERNELS],
    )


def format_row(row) -> str:
    raw = row["raw"]
    lines = [
        f"batch {row['batch']}, {row['stones']} stones, Newton {row['solver_iterations']}, "
        f"cap {row['contact_cap']}, {row['strategy']}{bench_step.controller_label(row)}, "
        f"{row['n_steps']} steps: call "
        f"{row['wall_s']:.3f} s ({row['traced_s']:.3f} s traced), kernels "
        f"{row['kernel_s']:.3f} s; {row['wall_per_env_step_s']:.3e} s per env-step, "
        f"{row['kernels_per_step']:.0f} kernels per step",
        f"raw MJX: call {raw['wall_s']:.3f} s ({raw['traced_s']:.3f} s traced), kernels "
        f"{raw['kernel_s']:.3f} s; {raw['wall_per_env_step_s']:.3e} s per env-step, "
        f"{raw['kernels_per_step']:.0f} kernels per step",
        f"{'scope':>11} {'share':>6} {'kernel s':>9} {'kernels/step':>12}",
    ]
    for name, s in row["scopes"].items():
        lines.append(
            f"{name:>11} {s['share']:>6.3f} {s['seconds']:>9.3f} {s['kernels_per_step']:>12.1f}"
        )
    controller = [k for k in row.get("sources", ()) if k["scope"] == "controller"][:5]
    if controller:
        lines.append(
            "the controller's sources with the most time: "
            + ", ".join(
                f"{k['source'] or '?'} ({k['share']:.3f}, {k['kernels_per_step']:.1f}/step)"
                for k in controller
            )
        )
    lines.append(
        "kernels with the most time: "
        + ", ".join(
            f"{k['op']} ({k['scope']}, {k['seconds']:.3f} s)" for k in row["top_kernels"][:5]
        )
    )
    return "\n".join(lines)
