#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Deterministic structure-aware fuzzing of every file reader of vmo.

Each mutant of a small valid seed (test/fuzz_corpus: MEDIT, OFF, OBJ, PLY
ASCII and binary, STL ASCII and binary) is given to `vmo quality` and
`vmo optimize` under a memory limit and a timeout. A run fails the fuzzer
when it dies by a signal, times out, prints a sanitizer report, fails with
a message that names neither the input nor the output file, changes its input, leaves a
temporary file, or succeeds with an output whose element count differs from
the input's. The mutations: counts made huge, negative or zero; indices 0,
negative or out of range; numbers made nan, inf, 1e308, 1e-320; sections
repeated or removed; truncation anywhere; CRLF line ends; a very long line;
binary garbage; byte flips and header fields of the binary formats.

usage: fuzz_readers.py VMO WORKDIR CORPUS [--mutants N] [--seed S]
                       [--memory-mb M] [--timeout S] [--sanitizer]
With --sanitizer (a vmo built with AddressSanitizer; implied when
ASAN_OPTIONS is set), the memory limit is given to the sanitizer
(hard_rss_limit_mb) instead of the address space.
"""
import argparse
import hashlib
import json
import os
import random
import re
import resource
import shutil
import struct
import subprocess
import sys
import time

NUMBER = re.compile(rb"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
INTEGER = re.compile(rb"(?<![\w.+-])\d+(?![\w.])")
SPECIAL_NUMBERS = [b"nan", b"inf", b"-inf", b"1e308", b"-1e308", b"1e-320", b"1e154", b"-0", b"NaN", b"1e400"]
SPECIAL_INTEGERS = [b"0", b"-1", b"1000000000", b"2147483647", b"2147483648", b"4294967296",
                    b"9223372036854775807", b"99999999999999999999", b"-2147483648", b"1"]


def tokens(data, pattern):
    return [m.span() for m in pattern.finditer(data)]


def replace_span(data, span, new):
    return data[:span[0]] + new + data[span[1]:]


def text_mutation(rng, data, ext):
    """One structure-aware change of a text file."""
    kind = rng.randrange(12)
    lines = data.split(b"\n")
    if kind == 0:  # an integer (a count or an index) made extreme
        spans = tokens(data, INTEGER)
        if spans:
            return replace_span(data, rng.choice(spans), rng.choice(SPECIAL_INTEGERS + [str(rng.randrange(-3, 40)).encode()]))
    if kind == 1:  # a number made non-finite or extreme
        spans = tokens(data, NUMBER)
        if spans:
            return replace_span(data, rng.choice(spans), rng.choice(SPECIAL_NUMBERS))
    if kind == 2:  # truncated anywhere
        return data[:rng.randrange(len(data) + 1)]
    if kind == 3:  # CRLF line ends
        return data.replace(b"\n", b"\r\n")
    if kind == 4:  # a very long line
        at = rng.randrange(len(lines) + 1)
        filler = rng.choice([b"1 " * 60000, b"x" * 200000, b"0" * 100000])
        return b"\n".join(lines[:at] + [filler] + lines[at:])
    if kind == 5:  # a line repeated, or a whole section (MEDIT keyword to the next keyword)
        if ext == "mesh" and rng.random() < 0.7:
            keywords = [i for i, l in enumerate(lines) if l[:1].isalpha()]
            if len(keywords) > 1:
                k = rng.randrange(len(keywords) - 1)
                section = lines[keywords[k]:keywords[k + 1]]
                at = rng.choice(keywords)
                return b"\n".join(lines[:at] + section + lines[at:])
        i = rng.randrange(len(lines))
        return b"\n".join(lines[:i] + [lines[i]] * rng.randint(2, 5) + lines[i:])
    if kind == 6:  # a line removed, or a whole section
        if ext == "mesh" and rng.random() < 0.5:
            keywords = [i for i, l in enumerate(lines) if l[:1].isalpha()]
            if len(keywords) > 1:
                k = rng.randrange(len(keywords) - 1)
                return b"\n".join(lines[:keywords[k]] + lines[keywords[k + 1]:])
        i = rng.randrange(len(lines))
        return b"\n".join(lines[:i] + lines[i + 1:])
    if kind == 7:  # binary garbage inserted
        at = rng.randrange(len(data) + 1)
        return data[:at] + bytes(rng.randrange(256) for _ in range(rng.randint(1, 64))) + data[at:]
    if kind == 8:  # bytes flipped
        b = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            if b:
                b[rng.randrange(len(b))] = rng.randrange(256)
        return bytes(b)
    if kind == 9:  # a keyword's case or spelling changed
        words = [m.span() for m in re.finditer(rb"[A-Za-z_]{3,}", data)]
        if words:
            s = rng.choice(words)
            w = data[s[0]:s[1]]
            return replace_span(data, s, rng.choice([w.lower(), w.upper(), w[:-1], w + w[-1:], b""]))
    if kind == 10:  # two numbers swapped between lines
        spans = tokens(data, NUMBER)
        if len(spans) > 1:
            a, b = sorted(rng.sample(spans, 2))
            return data[:a[0]] + data[b[0]:b[1]] + data[a[1]:b[0]] + data[a[0]:a[1]] + data[b[1]:]
    # an empty file, or only whitespace
    return rng.choice([b"", b"\n\n", b" ", data[:1]])


def ply_header_end(data):
    i = data.find(b"end_header\n")
    return -1 if i < 0 else i + len(b"end_header\n")


def binary_mutation(rng, data, ext):
    """One change of a binary PLY or STL file: its header and counts, or its records."""
    kind = rng.randrange(6)
    if ext == "ply":
        end = ply_header_end(data)
        if end > 0 and kind < 3:
            header = text_mutation(rng, data[:end], "ply") if kind < 2 else data[:end].replace(b"uchar int", rng.choice(
                [b"uint int", b"int int", b"uchar float", b"uchar double", b"char int", b"float int"]))
            return header + data[end:]
    if ext == "stl" and kind < 3 and len(data) >= 84:
        count = rng.choice([0, 1, 7, 8, 2 ** 31 - 1, 2 ** 32 - 1, rng.randrange(100)])
        if kind == 0:
            return data[:80] + struct.pack("<I", count) + data[84:]
        if kind == 1:  # a coordinate made nan, inf or huge
            t = rng.randrange(max(1, (len(data) - 84) // 50))
            at = 84 + 50 * t + 12 + 4 * rng.randrange(9)
            value = rng.choice([float("nan"), float("inf"), 3.4e38, 1e-45])
            return data[:at] + struct.pack("<f", value) + data[at + 4:]
        return b"solid " + data[6:]  # a binary file whose header says "solid"
    if kind == 3:
        return data[:rng.randrange(len(data) + 1)]
    if kind == 4:  # a 4-byte field made extreme
        at = rng.randrange(max(1, len(data) - 4))
        value = rng.choice([0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, 0, 0x7FC00000, 0x7F800000])
        return data[:at] + struct.pack("<I", value) + data[at + 4:]
    b = bytearray(data)
    for _ in range(rng.randint(1, 16)):
        if b:
            b[rng.randrange(len(b))] = rng.randrange(256)
    return bytes(b)


def mutate(rng, seed_data, ext, binary):
    data = seed_data
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        data = binary_mutation(rng, data, ext) if binary else text_mutation(rng, data, ext)
    return data


def run(cmd, args, cwd):
    def limit():
        if not args.sanitizer:
            memory = args.memory_mb * 1024 * 1024
            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    env = dict(os.environ)
    if args.sanitizer:
        env["ASAN_OPTIONS"] = (os.environ.get("ASAN_OPTIONS", "") + ":").lstrip(":") + "hard_rss_limit_mb=%d:max_allocation_size_mb=%d:allocator_may_return_null=0:detect_leaks=1:abort_on_error=0" % (
            args.memory_mb, args.memory_mb)
        env["UBSAN_OPTIONS"] = "halt_on_error=1:print_stacktrace=1"
    try:
        p = subprocess.run(cmd, cwd=cwd, capture_output=True, timeout=args.timeout, preexec_fn=limit, env=env)
        return p.returncode, p.stdout.decode("utf-8", "replace"), p.stderr.decode("utf-8", "replace")
    except subprocess.TimeoutExpired:
        return None, "", ""


def element_count(vmo, path, args, cwd):
    rc, out, _ = run([vmo, "quality", path, "--json"], args, cwd)
    if rc != 0:
        return None
    try:
        q = json.loads(out)
    except ValueError:
        return "invalid JSON from vmo quality --json: " + out[:300]
    return q.get("tetrahedra", q.get("triangles"))


def check(vmo, args, work, name, failures, outcomes):
    path = os.path.join(work, name)
    digest = hashlib.sha256(open(path, "rb").read()).hexdigest()
    ext = name.rsplit(".", 1)[1]
    out_name = "out." + ext
    problems = []
    for cmd in ([vmo, "quality", name], [vmo, "optimize", name, "-o", out_name, "--iterations", "3"]):
        if os.path.exists(os.path.join(work, out_name)):
            os.remove(os.path.join(work, out_name))
        rc, out, err = run(cmd, args, work)
        what = " ".join(cmd[1:])
        key = "%s %s" % (cmd[1], "timeout" if rc is None else "exit %d" % rc)
        outcomes[key] = outcomes.get(key, 0) + 1
        if rc is None:
            problems.append("%s: timed out after %g s" % (what, args.timeout))
            continue
        if rc < 0 or rc >= 128:
            problems.append("%s: killed by signal %d" % (what, -rc if rc < 0 else rc - 128))
        if "Sanitizer" in err or "runtime error:" in err:
            problems.append("%s: sanitizer report: %s" % (what, err[:2000]))
        if rc not in (0, None) and rc > 0 and name not in err and out_name not in err:
            problems.append("%s: exit %d with a message that names no file: %s" % (what, rc, err.strip()[:300]))
        if rc == 0 and cmd[1] == "optimize":
            before, after = element_count(vmo, name, args, work), element_count(vmo, out_name, args, work)
            if before is None or after != before:
                problems.append("%s: output has %s elements, input %s" % (what, after, before))
    if hashlib.sha256(open(path, "rb").read()).hexdigest() != digest:
        problems.append("the input was changed")
    left = [f for f in os.listdir(work) if ".tmp." in f]
    if left:
        problems.append("temporary files left: %s" % left)
        for f in left:
            os.remove(os.path.join(work, f))
    if problems:
        keep = os.path.join(work, "failures")
        os.makedirs(keep, exist_ok=True)
        shutil.copy(path, os.path.join(keep, "%03d-%s" % (len(failures), name)))
        failures.append((name, problems))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("vmo")
    parser.add_argument("work")
    parser.add_argument("corpus")
    parser.add_argument("--mutants", type=int, default=1400)
    parser.add_argument("--seed", type=int, default=20261224)
    parser.add_argument("--memory-mb", type=int, default=2048)
    parser.add_argument("--timeout", type=float, default=30)
    parser.add_argument("--sanitizer", action="store_true")
    args = parser.parse_args()
    # A vmo built with AddressSanitizer runs with ASAN_OPTIONS set (scripts/sanitize.sh).
    args.sanitizer = args.sanitizer or bool(os.environ.get("ASAN_OPTIONS"))
    vmo = os.path.abspath(args.vmo)
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    seeds = sorted(f for f in os.listdir(args.corpus) if not f.startswith("."))
    rng = random.Random(args.seed)
    failures = []
    outcomes = {}
    start = time.time()
    # The seeds themselves must pass, then their mutants in a fixed order.
    for i in range(len(seeds) + args.mutants):
        seed = seeds[i % len(seeds)]
        data = open(os.path.join(args.corpus, seed), "rb").read()
        ext = seed.rsplit(".", 1)[1]
        binary = "binary" in seed
        if i >= len(seeds):
            data = mutate(rng, data, ext, binary)
        name = "m%05d-%s" % (i, seed)
        with open(os.path.join(args.work, name), "wb") as f:
            f.write(data)
        check(vmo, args, args.work, name, failures, outcomes)
        if not failures or failures[-1][0] != name:
            os.remove(os.path.join(args.work, name))
    for name, problems in failures:
        print("FAILED: %s (kept in %s/failures)" % (name, args.work))
        for p in problems:
            print("  " + p)
    total = len(seeds) + args.mutants
    print("fuzz_readers: outcomes: " + ", ".join("%s: %d" % kv for kv in sorted(outcomes.items())))
    print("fuzz_readers: %d files (%d seeds, %d mutants) in %.0f s" % (total, len(seeds), args.mutants, time.time() - start))
    print("%d passed, %d failed" % (total - len(failures), len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
