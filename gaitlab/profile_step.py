"""Where the MJX pipeline's step time goes (issue: performance): `gaitlab bench profile`.

`bench step` times the whole rollout step (c) against raw MJX (a); this traces one call of the
same compiled function (c) with jax.profiler and sums its kernels' time by the part of
`mjx_sim.step` they come from (mjx_sim.STEP_SCOPES: controller, push, physics, failure,
statistics, freeze; `other` for the scan around them and what carries no scope).

A kernel is attributed by its HLO instruction's `op_name` (JAX's name stack, with the named
scopes in it) in the compiled module's text; a fusion carries its root's (or, with none, counts
for the scope most of its fused instructions have), so a fusion that XLA built from two parts
counts for one. Loops and conditionals are not kernels: their bodies' are
counted instead (on a CPU the trace also holds an event for the whole loop). Times are the
trace's kernel durations (device kernels on a GPU, the runtime's thunks on a CPU), summed over
the call; `kernel_s` below `wall_s` is time between kernels (launches, the host; on a CPU
independent kernels may also run at once, on two threads, and sum to more than the wall time).
"""

import collections
import gzip
import json
import pathlib
import re
import tempfile
import time

import jax

from gaitlab import bench_step, mjx_sim

OTHER = "other"
UNATTRIBUTED = "unattributed"   # a device's kernel that no HLO instruction of the module names
TOP_KERNELS = 40        # the row keeps the kernels with the most time
# Instructions whose trace events enclose other kernels' (on a CPU) or are none (a GPU's loops).
CONTAINERS = frozenset({"while", "conditional", "call", "tuple", "get-tuple-element",
                        "parameter", "constant", "bitcast"})
_COMPUTATION = re.compile(r"^\s*(?:ENTRY\s+)?%?([\w.\-]+)\s.*->.*\{\s*$")
_INSTRUCTION = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=\s*(.*)$")
_OPCODE = re.compile(r"(?:^|[\s}\]])([a-z][a-z0-9\-]*)\(")
_OP_NAME = re.compile(r'op_name="([^"]*)"')
_CALLS = re.compile(r"calls=%?([\w.\-]+)")


def hlo_instructions(hlo_text: str) -> dict[str, tuple[str, tuple[str, ...]]]:
    """{instruction name: (opcode, op_names)} of an HLO module's text, every computation's
    instructions (names are unique in a module): op_names is the instruction's own op_name,
    or where it has none those of the computation it calls (a fusion's instructions)."""
    own, calls, members, computation = {}, {}, collections.defaultdict(list), None
    for line in hlo_text.splitlines():
        if line.lstrip().startswith(("HloModule", "//")):
            continue
        header = _COMPUTATION.match(line)
        if header and " = " not in line:
            computation = header.group(1)
            continue
        m = _INSTRUCTION.match(line)
        if not m:
            continue
        rest = m.group(2)
        opcode, op_name, called = _OPCODE.search(rest), _OP_NAME.search(rest), _CALLS.search(rest)
        own[m.group(1)] = (opcode.group(1) if opcode else "", op_name.group(1) if op_name else "")
        if called:
            calls[m.group(1)] = called.group(1)
        if op_name and computation is not None:
            members[computation].append(op_name.group(1))
    out = {name: (opcode, (op_name,) if op_name else tuple(members.get(calls.get(name), ())))
           for name, (opcode, op_name) in own.items()}
    # A GPU kernel may be named after its fusion's computation, or with "." and "-" as "_".
    aliases = {computation: name for name, computation in calls.items()}
    aliases.update({re.sub(r"[.\-]", "_", name): name for name in own})
    return {**{a: out[name] for a, name in aliases.items() if a not in out}, **out}


def scope_of(op_names, scopes=mjx_sim.STEP_SCOPES) -> str:
    """The scope most of the JAX name stacks `op_names` lie in (the first of `scopes` that is a
    component of each), else OTHER."""
    votes = collections.Counter()
    for op_name in op_names:
        votes[next((part for part in op_name.split("/") if part in scopes), OTHER)] += 1
    return votes.most_common(1)[0][0] if votes else OTHER


def kernels(trace_events, instructions, scopes=mjx_sim.STEP_SCOPES) -> list[dict]:
    """[{op, scope, seconds, calls}] of the trace's kernel events (complete events naming an
    HLO op of `instructions` in their args, else by their own name; containers left out),
    most time first. From a device's process where the trace has one (a GPU's kernels, not the
    host's launches; there a kernel no instruction names, e.g. one of a command buffer, counts
    as UNATTRIBUTED under its own name), else from the process with the most kernel time."""
    names = {e.get("pid"): str((e.get("args") or {}).get("name", "")) for e in trace_events
             if e.get("ph") == "M" and e.get("name") == "process_name"}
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
    pid = max(devices & per_process.keys() or per_process,
              key=lambda k: sum(per_process[k].values()))
    return [{"op": op, "scope": scope[op], "seconds": seconds, "calls": calls[pid][op]}
            for op, seconds in per_process[pid].most_common()]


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


def _trace_events(log_dir: pathlib.Path) -> list:
    paths = sorted(log_dir.glob("plugins/profile/*/*.trace.json.gz"))
    if not paths:
        raise RuntimeError(f"bench profile: jax.profiler wrote no trace under {log_dir}")
    with gzip.open(paths[-1]) as f:
        doc = json.load(f)
    return doc["traceEvents"] if isinstance(doc, dict) else doc


def traced_kernels(compiled, args, scopes=mjx_sim.STEP_SCOPES) -> tuple[list[dict], float]:
    """(`kernels` of one call compiled(*args), traced; its wall seconds)."""
    instructions = hlo_instructions(compiled.as_text())
    with tempfile.TemporaryDirectory(prefix="gaitlab-profile-") as log_dir:
        jax.profiler.start_trace(log_dir, create_perfetto_trace=True)
        try:
            t0 = time.perf_counter()
            jax.block_until_ready(compiled(*args))
            wall_s = time.perf_counter() - t0
        finally:
            jax.profiler.stop_trace()
        found = kernels(_trace_events(pathlib.Path(log_dir)), instructions, scopes)
    if not found:
        raise RuntimeError("bench profile: the trace holds no kernel event of the compiled "
                           "module (on a CPU, XLA_FLAGS needs --xla_cpu_enable_xprof_traceme"
                           "=true before JAX starts; the CLI sets it)")
    return found, wall_s


def _timed_and_traced(fn, args, repeats):
    """(kernels, wall_s, traced_s) of jitted fn(*args): the median wall time of `repeats` calls,
    then one call traced."""
    compiled = fn.lower(*args).compile()
    wall_s, _ = bench_step.time_compiled(compiled, args, repeats)
    found, traced_s = traced_kernels(compiled, args)
    return found, wall_s, traced_s


def profile(c: bench_step.Config, n_steps: int = bench_step.N_STEPS, repeats: int = 3) -> dict:
    """One row: the pipeline function (c) of `bench step` for configuration c, timed as there
    (median of `repeats` calls, wall_s [s]; wall_per_env_step_s) and traced once (traced_s):
    kernel seconds, share and launches per scope. Raw MJX (a) along the same trajectory is
    timed and traced too (`raw`: its kernel seconds and launches against the pipeline's
    physics scope say whether physics itself costs more inside the pipeline, and the launches
    per step what the pipeline's extra kernels cost between them). Tracing slows the call (on
    a CPU several fold, each kernel paying a fixed cost, so small kernels weigh more); the
    shares are of the traced kernel time."""
    fns = bench_step.functions(c, n_steps)
    found, wall_s, traced_s = _timed_and_traced(*fns["pipe"], repeats)
    raw, raw_wall_s, raw_traced_s = _timed_and_traced(*fns["raw"], repeats)
    seconds, calls = by_scope(found), calls_by_scope(found)
    kernel_s = sum(seconds.values())
    env_steps = c.batch * n_steps
    return dict(
        batch=c.batch, stones=c.stones, solver_iterations=c.solver_iterations,
        contact_cap=c.contact_cap, strategy=c.strategy, n_steps=n_steps, wall_s=wall_s,
        wall_per_env_step_s=wall_s / env_steps, traced_s=traced_s, kernel_s=kernel_s,
        kernels_per_step=sum(calls.values()) / n_steps,
        scopes={name: {"seconds": s, "share": s / kernel_s,
                       "kernels_per_step": calls[name] / n_steps}
                for name, s in seconds.most_common()},
        raw=dict(wall_s=raw_wall_s, wall_per_env_step_s=raw_wall_s / env_steps,
                 traced_s=raw_traced_s, kernel_s=sum(k["seconds"] for k in raw),
                 kernels_per_step=sum(k["calls"] for k in raw) / n_steps),
        top_kernels=found[:TOP_KERNELS])


def format_row(row) -> str:
    raw = row["raw"]
    lines = [f"batch {row['batch']}, {row['stones']} stones, Newton {row['solver_iterations']}, "
             f"cap {row['contact_cap']}, {row['strategy']}, {row['n_steps']} steps: call "
             f"{row['wall_s']:.3f} s ({row['traced_s']:.3f} s traced), kernels "
             f"{row['kernel_s']:.3f} s; {row['wall_per_env_step_s']:.3e} s per env-step, "
             f"{row['kernels_per_step']:.0f} kernels per step",
             f"raw MJX: call {raw['wall_s']:.3f} s ({raw['traced_s']:.3f} s traced), kernels "
             f"{raw['kernel_s']:.3f} s; {raw['wall_per_env_step_s']:.3e} s per env-step, "
             f"{raw['kernels_per_step']:.0f} kernels per step",
             f"{'scope':>11} {'share':>6} {'kernel s':>9} {'kernels/step':>12}"]
    for name, s in row["scopes"].items():
        lines.append(f"{name:>11} {s['share']:>6.3f} {s['seconds']:>9.3f} "
                     f"{s['kernels_per_step']:>12.1f}")
    lines.append("kernels with the most time: " + ", ".join(
        f"{k['op']} ({k['scope']}, {k['seconds']:.3f} s)" for k in row["top_kernels"][:5]))
    return "\n".join(lines)
