#!/usr/bin/env python3
"""Hostile-input harness (issue 19): runs hundreds of bad inputs against the kestrel commands
that read files, under a timeout and an address-space limit, and classifies each outcome:

  clear error   exit 1, exactly one line on stderr
  correct       exit 0 (or 2 for care/dare without a solution) on input that may be accepted
  crash         killed by a signal, or exit status >= 128
  hang          still running at the timeout
  silent wrong  exit 0 on input that must be rejected
  partial       an output file (or a temporary beside it) left behind after an error
  other         any other exit status, or exit 1 without exactly one line

Inputs: truncations of each bundled example at many offsets, bit flips, empty files, binary
garbage, directories and nonexistent paths; for JSON also duplicate keys, NaN/Inf, wrong types,
absurd sizes, near-miss keys and deep nesting; for YAML an alias bomb; for .mat files written
here (uncompressed and compressed) truncations, bit flips and corrupted dimension fields.

  scripts/hostile_inputs.py [--kestrel build/release/bin/kestrel] [--timeout 20] [--memory-mb 2048]
                            [--list]   (print every case that is not a clear error or correct)
Exit status 0 when the last four columns are all zero, 1 otherwise.
"""
import argparse
import json
import os
import random
import resource
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"


def mat_element(name, dims, real, imag=None, compress=False):
    """One v5 miMATRIX element of doubles (MathWorks, MAT-File Format), optionally compressed."""
    def sub(type_, payload):
        pad = (-len(payload)) % 8
        return struct.pack("<II", type_, len(payload)) + payload + b"\0" * pad
    flags = struct.pack("<II", 6 | (0x800 if imag is not None else 0), 0)
    body = sub(6, flags) + sub(5, struct.pack("<%di" % len(dims), *dims)) + sub(1, name.encode())
    body += sub(9, struct.pack("<%dd" % len(real), *real))
    if imag is not None:
        body += sub(9, struct.pack("<%dd" % len(imag), *imag))
    element = struct.pack("<II", 14, len(body)) + body
    if compress:
        data = zlib.compress(element)
        return struct.pack("<II", 15, len(data)) + data
    return element


def mat_file(variables, compress=False):
    header = b"MATLAB 5.0 MAT-file, written by kestrel hostile_inputs.py".ljust(116, b" ")
    header += b"\0" * 8 + struct.pack("<H", 0x0100) + b"IM"
    return header + b"".join(mat_element(*v, compress=compress) for v in variables)


def frf_mat(compress):
    nw = 60
    w = [10 ** (0.5 + 3.0 * k / (nw - 1)) for k in range(nw)]
    g = [1 / (1j * x * (0.01j * x + 1)) for x in w]
    return mat_file([("w", [nw, 1], w), ("H", [1, 1, nw], [z.real for z in g], [z.imag for z in g])],
                    compress)


class Case:
    def __init__(self, name, args, must_reject, outputs=(), timeout=None):
        self.name, self.args, self.must_reject = name, args, must_reject
        self.outputs, self.timeout = list(outputs), timeout


def limit_memory(megabytes):
    def apply():
        limit = megabytes * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return apply


def run_case(kestrel, case, timeout, memory_mb, work):
    for out in case.outputs:
        if out.exists():
            shutil.rmtree(out) if out.is_dir() else out.unlink()
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    try:
        done = subprocess.run([kestrel] + case.args, capture_output=True, timeout=case.timeout or timeout,
                              preexec_fn=limit_memory(memory_mb), env=env, cwd=work)
    except subprocess.TimeoutExpired:
        return "hang", ""
    err = done.stderr.decode(errors="replace")
    rc = done.returncode
    if rc < 0 or rc >= 128:
        return "crash", err
    if rc in (0, 2):
        if rc == 2 and case.args[0] not in ("care", "dare"):
            return "other", err
        return ("silent wrong" if case.must_reject else "correct"), err
    left = [str(o) for o in case.outputs if o.exists()]
    for o in case.outputs:
        parent = o.parent
        if parent.exists():
            left += [str(p) for p in parent.iterdir() if p.name.startswith("." + o.name)]
    if left:
        return "partial", err + " left: " + ", ".join(left)
    if rc == 1 and err.count("\n") == 1 and err.strip():
        return "clear error", err
    return "other", err


def text_mutations(rng, name, text, must_reject_flips=False):
    """(label, bytes, must_reject) for a text input."""
    data = text.encode()
    out = []
    cuts = sorted({0, 1, len(data) // 16, len(data) // 8, len(data) // 4, len(data) // 3,
                   len(data) // 2, 2 * len(data) // 3, 3 * len(data) // 4, 7 * len(data) // 8,
                   len(data) - 2, len(data) - 1} | {rng.randrange(len(data)) for _ in range(6)})
    for cut in cuts:
        if 0 <= cut < len(data):
            # Cutting only trailing whitespace leaves the same document.
            same = data[:cut].strip() == data.strip()
            out.append(("truncated at %d/%d" % (cut, len(data)), data[:cut], not same))
    for k in range(10):
        flipped = bytearray(data)
        at = rng.randrange(len(data))
        flipped[at] ^= 1 << rng.randrange(8)
        out.append(("bit flip at %d" % at, bytes(flipped), must_reject_flips))
    out.append(("empty file", b"", True))
    out.append(("binary garbage", bytes(rng.randrange(256) for _ in range(2048)), True))
    out.append(("NUL bytes", b"\0" * 512, True))
    return out


def json_mutations(document):
    """Structural attacks on a JSON object: (label, text, must_reject)."""
    out = []
    keys = list(document.keys())
    text = json.dumps(document)
    first = keys[0]
    out.append(("duplicate key %s" % first, text[:-1] + ", %s: %s}" % (json.dumps(first), json.dumps(document[first])), True))
    for key in keys[:6]:
        value = document[key]
        if isinstance(value, (list, dict)):
            out.append(("%s as a string" % key, json.dumps(dict(document, **{key: "oops"})), True))
            out.append(("%s as a number" % key, json.dumps(dict(document, **{key: 7})), True))
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            out.append(("%s = NaN" % key, text.replace(json.dumps(key) + ": " + json.dumps(value), json.dumps(key) + ": NaN", 1), True))
            out.append(("%s = 1e999" % key, text.replace(json.dumps(key) + ": " + json.dumps(value), json.dumps(key) + ": 1e999", 1), True))
            out.append(("%s as a string" % key, json.dumps(dict(document, **{key: "x"})), True))
        alt = key.upper() if key.upper() != key else key.lower()
        if alt != key and alt not in document:
            renamed = {(alt if k == key else k): v for k, v in document.items()}
            out.append(("near-miss key %s" % alt, json.dumps(renamed), True))
    out.append(("deep nesting", "[" * 100000 + "]" * 100000, True))
    out.append(("top-level array", "[1, 2, 3]", True))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kestrel", default=str(ROOT / "build/release/bin/kestrel"))
    parser.add_argument("--timeout", type=float, default=20)
    parser.add_argument("--memory-mb", type=int, default=2048)
    parser.add_argument("--list", action="store_true")
    parser.add_argument("--seed", type=int, default=19)
    args = parser.parse_args()
    kestrel = str(Path(args.kestrel).resolve())
    rng = random.Random(args.seed)
    work = Path(tempfile.mkdtemp(prefix="kestrel_hostile_"))
    inputs = work / "in"
    inputs.mkdir()
    out_dir = work / "out"
    out_dir.mkdir()
    counter = [0]

    def save(data, suffix):
        counter[0] += 1
        path = inputs / ("%04d%s" % (counter[0], suffix))
        path.write_bytes(data if isinstance(data, bytes) else data.encode())
        return path

    cases = []
    out_json = out_dir / "result.json"

    def model_cases(command, source, extra=()):
        text = source.read_text()
        for label, data, reject in text_mutations(rng, source.name, text):
            path = save(data, ".json")
            cases.append(Case("%s %s: %s" % (command, source.name, label),
                              [command, "--model", str(path)] + list(extra), reject))
        for label, data, reject in json_mutations(json.loads(text)):
            path = save(data, ".json")
            cases.append(Case("%s %s: %s" % (command, source.name, label),
                              [command, "--model", str(path)] + list(extra), reject))

    # Model readers.
    models = sorted((ROOT / "data/models").glob("*.json"))
    for model in models:
        model_cases("info", model)
    model_cases("poles", models[0])
    model_cases("c2d", models[0], ["--ts", "1e-3", "--out", str(out_json)])
    for case in cases:
        if case.args[0] == "c2d":
            case.outputs = [out_json]
    for bad, label in (({"A": [], "B": [], "C": [], "D": [], "n": 0, "m": 1000000000000, "p": 0}, "m = 1e12"),
                       ({"A": [], "B": [], "C": [], "D": [], "n": 0, "m": 100000000, "p": 0}, "m = 1e8"),
                       ({"A": [[-1]], "B": [[1]], "C": [[1]], "D": [[0]], "TS": 0.1}, "TS"),
                       ({"A": [[-1]], "B": [[1, 1]], "C": [[1], [1]], "D": [[0, 0], [0, 0]], "NCON": 1, "nmeas": 1}, "NCON")):
        cases.append(Case("info: " + label, ["info", "--model", str(save(json.dumps(bad), ".json"))], True))
    cases.append(Case("info: A twice", ["info", "--model", str(save('{"A": [[-1]], "B": [[1]], "C": [[1]], "D": [[0]], "A": [[1]]}', ".json"))], True))
    # Paths that are not files.
    for command in (["info", "--model"], ["care", "--in"], ["dualstage", "design", "--out", str(out_dir / "d"), "--config"],
                    ["weights", "fit", "--nominal", str(models[0]), "--out", str(out_json), "--report", str(out_dir / "r.json"), "--frf"],
                    ["care", "--sparse", "--in"], ["codegen", "--out", str(out_dir / "gen"), "--design"]):
        for label, path in (("a directory", str(inputs)), ("a nonexistent path", str(inputs / "absent.json")),
                            ("a directory named .mat", str(work / "dir.mat"))):
            (work / "dir.mat").mkdir(exist_ok=True)
            cases.append(Case(" ".join(command[:2]) + ": " + label, command + [path], True,
                              outputs=[out_json, out_dir / "d", out_dir / "gen"]))

    # Riccati problems.
    problem = {"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]}
    problem_text = json.dumps(problem, indent=1)
    for command in ("care", "dare"):
        for label, data, reject in text_mutations(rng, "problem.json", problem_text) + \
                [(l, t.encode(), r) for l, t, r in json_mutations(problem)]:
            cases.append(Case("%s problem: %s" % (command, label),
                              [command, "--in", str(save(data, ".json")), "--out", str(out_json)],
                              reject, outputs=[out_json]))

    # Configurations (JSON, YAML with an alias bomb).
    config = (ROOT / "data/dualstage/default.json").read_text()
    config_doc = json.loads(config)
    design_out = out_dir / "design"
    for label, data, reject in [(l, d, r) for l, d, r in text_mutations(rng, "default.json", config) if r] + \
            [(l, t.encode(), r) for l, t, r in json_mutations(config_doc)]:
        cases.append(Case("design config: " + label,
                          ["dualstage", "design", "--config", str(save(data, ".json")), "--out", str(design_out)],
                          reject, outputs=[design_out], timeout=120))
    bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
        "a%d: &a%d [%s]\n" % (k, k, ", ".join(["*a%d" % (k - 1)] * 9)) for k in range(1, 9))
    for label, text in (("YAML alias bomb", bomb), ("YAML alias", "a: &x 1\nb: *x\n"),
                        ("YAML two documents", "controller: {sample_time: 1e-4}\n---\nfoo: 1\n"),
                        ("YAML .inf", "controller: {sample_time: .inf}\n"),
                        ("TOML duplicate", "[controller]\nsample_time = 1e-4\n[controller]\nsample_time = 2e-4\n")):
        suffix = ".toml" if "TOML" in label else ".yaml"
        cases.append(Case("design config: " + label,
                          ["dualstage", "design", "--config", str(save(text, suffix)), "--out", str(design_out)],
                          True, outputs=[design_out]))

    # FRF files: CSV (bundled) and .mat (written here, plain and compressed).
    frf_csv = (ROOT / "data/frf/gimbal_run1.csv").read_text()
    fit = lambda path: ["weights", "fit", "--frf", str(path), "--nominal", str(ROOT / "data/models/gimbal_nominal.json"),
                        "--order", "1", "--out", str(out_json), "--report", str(out_dir / "fit.json")]
    for label, data, reject in [m for m in text_mutations(rng, "gimbal_run1.csv", frf_csv) if m[2]][:16]:
        cases.append(Case("weights fit csv: " + label, fit(save(data, ".csv")), reject,
                          outputs=[out_json, out_dir / "fit.json"], timeout=60))
    for compress in (False, True):
        data = frf_mat(compress)
        kind = "compressed .mat" if compress else ".mat"
        for cut in sorted({0, 64, 127, 128, 130, len(data) // 4, len(data) // 2, 3 * len(data) // 4, len(data) - 8,
                           len(data) - 1} | {rng.randrange(128, len(data)) for _ in range(20)}):
            cases.append(Case("weights fit %s: truncated at %d/%d" % (kind, cut, len(data)), fit(save(data[:cut], ".mat")),
                              True, outputs=[out_json, out_dir / "fit.json"], timeout=60))
        for _ in range(10):
            flipped = bytearray(data)
            at = rng.randrange(128, len(data))
            flipped[at] ^= 1 << rng.randrange(8)
            # A flip in the stored numbers of a plain .mat is a different valid file.
            cases.append(Case("weights fit %s: bit flip at %d" % (kind, at), fit(save(bytes(flipped), ".mat")),
                              False, outputs=[out_json, out_dir / "fit.json"], timeout=60))
    plain = frf_mat(False)
    dims_at = plain.find(struct.pack("<3i", 1, 1, 60))
    for value in (0x7FFFFFFF, 100000000, 61, 0):
        corrupt = bytearray(plain)
        corrupt[dims_at + 8:dims_at + 12] = struct.pack("<i", value)
        cases.append(Case("weights fit .mat: H dimension %d" % value, fit(save(bytes(corrupt), ".mat")), True,
                          outputs=[out_json, out_dir / "fit.json"], timeout=60))
    for label, data in (("empty .mat", b""), ("garbage .mat", bytes(rng.randrange(256) for _ in range(4096)))):
        cases.append(Case("weights fit: " + label, fit(save(data, ".mat")), True, outputs=[out_json]))

    # Sparse models: the bundled rail .mat (data/README.md).
    rail = ROOT / "data/rail/rail_371.mat"
    if rail.exists():
        data = rail.read_bytes()
        sparse = lambda path: ["care", "--sparse", "--in", str(path), "--out", str(out_json)]
        for cut in sorted({0, 128, 200, len(data) // 8, len(data) // 4, len(data) // 2, 3 * len(data) // 4,
                           len(data) - 1} | {rng.randrange(128, len(data)) for _ in range(12)}):
            cases.append(Case("care --sparse rail .mat: truncated at %d/%d" % (cut, len(data)), sparse(save(data[:cut], ".mat")),
                              True, outputs=[out_json], timeout=60))
        for _ in range(10):
            flipped = bytearray(data)
            at = rng.randrange(128, len(data))
            flipped[at] ^= 1 << rng.randrange(8)
            cases.append(Case("care --sparse rail .mat: bit flip at %d" % at, sparse(save(bytes(flipped), ".mat")),
                              False, outputs=[out_json], timeout=60))

    tally = {}
    listed = []
    for case in cases:
        outcome, err = run_case(kestrel, case, args.timeout, args.memory_mb, work)
        tally[outcome] = tally.get(outcome, 0) + 1
        if outcome not in ("clear error", "correct"):
            listed.append("%-12s %s | %s" % (outcome, case.name, err.strip().replace("\n", " / ")[:300]))
    columns = ["clear error", "correct", "crash", "hang", "silent wrong", "partial", "other"]
    print("inputs tried: %d" % len(cases))
    print(" | ".join("%s %d" % (c, tally.get(c, 0)) for c in columns))
    if args.list:
        print("\n".join(listed))
    shutil.rmtree(work, ignore_errors=True)
    return 0 if all(tally.get(c, 0) == 0 for c in columns[2:]) else 1


if __name__ == "__main__":
    sys.exit(main())
