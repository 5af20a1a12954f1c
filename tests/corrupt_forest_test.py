#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Deterministic corruption of a small forest, file by file: flipped bytes across each file's
length, truncations, deletions, junk files, JSON values of the wrong type, huge and negative
numbers, a FIFO. For every case:
  - bt-info --validate exits non-zero, unless the forest still means the same (then bt-render
    must give the clean image), and never hangs;
  - bt-render either fails with one line naming a problem, or writes exactly the clean image.
Never a different image with exit 0. Usage: corrupt_forest_test.py BIN_DIR"""
import concurrent.futures
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile

BIN = sys.argv[1]
RENDER = ["--size", "24", "--frames", "50"]


def run(cmd, timeout=30):
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stderr
    except subprocess.TimeoutExpired:
        return "timeout", ""


def main():
    tmp = tempfile.mkdtemp()
    fails, passes, counts = [], 0, {}
    try:
        raw = os.path.join(tmp, "v.raw")
        subprocess.run([f"{BIN}/bt-synth", "-o", raw, "--dims", "20", "18", "12", "--type", "float32"], check=True,
                       capture_output=True)
        clean = os.path.join(tmp, "clean.btf")
        subprocess.run([f"{BIN}/bt-build", raw, "-o", clean, "-N", "4", "-D", "2", "-q"], check=True)
        clean_png = os.path.join(tmp, "clean.png")
        subprocess.run([f"{BIN}/bt-render", clean, "-o", clean_png] + RENDER, check=True, capture_output=True)
        clean_image = open(clean_png, "rb").read()
        rng = random.Random(29)
        files = sorted(os.listdir(clean))

        cases = []  # (class, description, function that damages the forest folder)

        def flip(name, at):
            def f(d):
                p = os.path.join(d, name)
                b = bytearray(open(p, "rb").read())
                b[at] ^= 0x5A
                open(p, "wb").write(b)
            return f

        for name in files:
            size = os.path.getsize(os.path.join(clean, name))
            # Binary files: spread over the length; JSON: fewer, its bytes are denser in meaning.
            k = 6 if name.endswith(".bin") else 3
            for at in sorted(set(rng.randrange(size) for _ in range(k))):
                cases.append(("flipped byte", f"{name} byte {at} of {size}", flip(name, at)))

            def trunc(name=name, size=size):
                def f(d):
                    os.truncate(os.path.join(d, name), size // 2)
                return f
            cases.append(("truncation", f"{name} cut to half", trunc()))

            def delete(name=name):
                return lambda d: os.remove(os.path.join(d, name))
            cases.append(("deletion", f"{name} deleted", delete()))

            def fifo(name=name):
                def f(d):
                    os.remove(os.path.join(d, name))
                    os.mkfifo(os.path.join(d, name))
                return f
            cases.append(("FIFO", f"{name} is a FIFO", fifo()))

        cases.append(("junk file", "tree_000099.bin added", lambda d: open(os.path.join(d, "tree_000099.bin"), "wb").write(b"junk")))

        def edit_json(name, path, value):
            def f(d):
                p = os.path.join(d, name)
                j = json.load(open(p))
                o = j
                for k in path[:-1]:
                    o = o[k]
                o[path[-1]] = value
                open(p, "w").write(json.dumps(j))
            return f

        meta = json.load(open(os.path.join(clean, "forest.json")))
        tree0 = json.load(open(os.path.join(clean, "tree_000000.json")))
        for key in meta:
            for label, value in (("wrong type", "text"), ("huge number", 1e300), ("negative number", -7)):
                cases.append((f"forest.json {label}", f"forest.json {key} = {value!r}", edit_json("forest.json", [key], value)))
        for key in tree0:
            for label, value in (("wrong type", [1, "x"]), ("huge number", 2 ** 62), ("negative number", -1)):
                cases.append((f"tree json {label}", f"tree_000000.json {key} = {value!r}", edit_json("tree_000000.json", [key], value)))
        # Values that are well-formed and wrong: what --validate must know the builder's rules for.
        for key, value in (("spacing", [0, 1, 1]), ("spacing", [-1, 1, 1]), ("spacing", [1e-300, 1, 1]),
                           ("value_range", [9, 0])):
            if key in meta:
                cases.append(("forest.json out of domain", f"forest.json {key} = {value}", edit_json("forest.json", [key], value)))
        for value in ([9, 0], [0, 1e30], [float("nan"), 1]):
            cases.append(("tree json out of domain", f"tree_000000.json value_range = {value}",
                          edit_json("tree_000000.json", ["value_range"], value)))

        def drop_key(name, key):
            def f(d):
                p = os.path.join(d, name)
                j = json.load(open(p))
                del j[key]
                open(p, "w").write(json.dumps(j))
            return f
        for key in meta:
            cases.append(("forest.json missing key", f"forest.json without {key}", drop_key("forest.json", key)))

        def one(i):
            cls, what, damage = cases[i]
            d = os.path.join(tmp, f"c{i}.btf")
            shutil.copytree(clean, d)
            damage(d)
            vrc, verr = run([f"{BIN}/bt-info", d, "--validate"])
            out = os.path.join(tmp, f"c{i}.png")
            rrc, rerr = run([f"{BIN}/bt-render", d, "-o", out] + RENDER)
            problem = None
            if vrc == "timeout" or rrc == "timeout":
                problem = f"hang (validate {vrc}, render {rrc})"
            elif rrc == 0:
                if not os.path.exists(out) or open(out, "rb").read() != clean_image:
                    problem = f"a different image with exit 0 (validate rc {vrc})"
            else:
                lines = [l for l in rerr.splitlines() if l.strip() and "warning" not in l]
                if len(lines) != 1 or os.path.exists(out):
                    problem = f"render rc {rrc} but {len(lines)} error lines / output left: {rerr[:300]!r}"
                elif vrc == 0:
                    problem = f"bt-render refused ({lines[0]}) what --validate passed"
            shutil.rmtree(d, ignore_errors=True)
            if os.path.exists(out):
                os.remove(out)
            return cls, (f"{cls}: {what}: {problem}" if problem else None)

        # Two at a time: each case is two short processes, mostly start-up.
        with concurrent.futures.ThreadPoolExecutor(2) as pool:
            for cls, problem in pool.map(one, range(len(cases))):
                counts[cls] = counts.get(cls, 0) + 1
                if problem:
                    fails.append(problem)
                else:
                    passes += 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("cases by class: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    for f in fails:
        print("FAIL: " + f)
    print(f"{passes} passed, {len(fails)} failed")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
