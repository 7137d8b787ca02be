"""The C shared by the hand-written FMUs (fmus/c/): the resource-URI helper and the seeded random
generator, compiled into a small driver program with the project's compiler and flags' dialect."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from fmus.packing import CC
from fmus.paths import C_DIR

DRIVER = r"""
#include <stdio.h>
#include <string.h>
#include <inttypes.h>
#include "fmu_uri.h"
#include "fmu_rng.h"

/* stdin, one command a line:
 *   uri TEXT            -> the path, or (null)        (TEXT "<NULL>" passes a NULL pointer)
 *   bits SEED STREAM N  -> N raw 64-bit outputs
 *   normal SEED STREAM N SPLIT -> N normals; after SPLIT draws the generator is copied (as
 *                          fmi2GetFMUstate does) and the copy continues the sequence */
int main(void) {
    char line[4096];
    while (fgets(line, sizeof line, stdin)) {
        line[strcspn(line, "\n")] = 0;
        if (strncmp(line, "uri ", 4) == 0) {
            const char *arg = line + 4;
            char *p = fmu_uri_to_path(strcmp(arg, "<NULL>") == 0 ? NULL : arg);
            printf("%s\n", p ? p : "(null)");
            free(p);
        } else {
            char kind[16];
            long seed, stream, n, split = -1;
            sscanf(line, "%15s %ld %ld %ld %ld", kind, &seed, &stream, &n, &split);
            FmuRng g, copy;
            fmu_rng_seed(&g, (int32_t)seed, (uint32_t)stream);
            FmuRng *use = &g;
            for (long k = 0; k < n; k++) {
                if (k == split) { copy = g; use = &copy; memset(&g, 0, sizeof g); }
                if (kind[0] == 'b') printf("%" PRIu64 " ", fmu_rng_next(use));
                else printf("%.17g ", fmu_rng_normal(use));
            }
            printf("\n");
        }
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    folder = tmp_path_factory.mktemp("shared_c")
    (folder / "driver.c").write_text(DRIVER)
    exe = folder / "driver"
    proc = subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-Wno-unused-function",
                           f"-I{C_DIR}", "-o", str(exe), str(folder / "driver.c"), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr

    def run(*commands: str) -> list[str]:
        out = subprocess.run([str(exe)], input="\n".join(commands) + "\n", capture_output=True,
                             text=True, check=True).stdout
        return out.splitlines()
    return run


@pytest.mark.parametrize("uri, path", [
    ("file:///tmp/res/", "/tmp/res/"),
    ("file:/tmp/res", "/tmp/res"),
    ("file://localhost/tmp/res", "/tmp/res"),
    ("file://LocalHost/tmp/res", "/tmp/res"),
    ("file:///tmp/a%20b/%41%6a%2F", "/tmp/a b/Aj/"),
    ("file:///tmp/100%25", "/tmp/100%"),
    ("file:///tmp/a%2", "/tmp/a%2"),          # malformed escapes are kept as written
    ("file:///tmp/a%zz", "/tmp/a%zz"),
    ("/plain/abs%20path", "/plain/abs%20path"),  # a path, not a URI: taken as it is
    ("file:///tmp/a%00b", None),               # an escaped NUL would cut the path
    ("file://server/share/res", None),         # another host: not a local file
    ("file://localhostx/res", None),
    ("file://localhost", None),
    ("file:relative/res", None),
    ("http://example.org/res", None),
    ("relative/res", None),
    ("", None),
    ("<NULL>", None),
])
def test_resource_uri_to_path(driver, uri, path):
    assert driver(f"uri {uri}") == [path or "(null)"]


def test_resource_uri_round_trips_pythons_file_uris(driver, tmp_path):
    # what fmpy and other importers pass: pathlib's percent-encoded file URI of the folder
    folder = tmp_path / "resources with spaces, 100% ünïcode#[x]"
    assert driver(f"uri {folder.as_uri()}/") == [f"{folder}/"]


MASK = (1 << 64) - 1


def _reference_bits(seed: int, stream: int, n: int) -> list[int]:
    """xoshiro256** seeded by SplitMix64 from seed * 0x2545F4914F6CDD1D + 12345 + stream *
    0xD1B54A32D192ED03 (mod 2^64), written from the published algorithms."""
    x = ((seed & 0xFFFFFFFF) * 0x2545F4914F6CDD1D + 12345 + stream * 0xD1B54A32D192ED03) & MASK
    s = []
    for _ in range(4):
        x = (x + 0x9E3779B97F4A7C15) & MASK
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        s.append(z ^ (z >> 31))

    def rotl(v, k):
        return ((v << k) | (v >> (64 - k))) & MASK

    out = []
    for _ in range(n):
        out.append((rotl((s[1] * 5) & MASK, 7) * 9) & MASK)
        t = (s[1] << 17) & MASK
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
    return out


@pytest.mark.parametrize("seed, stream", [(1, 0), (123456, 0), (-7, 0), (1, 0x7F10), (5, 0x6A46)])
def test_random_bits_are_xoshiro256starstar(driver, seed, stream):
    # stream 0 is the plant's sensor noise: this pins its sequence to the algorithm it always had
    (line,) = driver(f"bits {seed} {stream} 8")
    assert [int(v) for v in line.split()] == _reference_bits(seed, stream, 8)


def test_streams_and_seeds_give_different_sequences(driver):
    lines = driver("bits 1 0 4", "bits 1 1 4", "bits 2 0 4", "bits 1 0 4")
    assert lines[0] == lines[3]
    assert len(set(lines)) == 3


def test_normals_are_standard_and_survive_a_state_copy(driver):
    n = 200_000
    whole, copied = driver(f"normal 3 9 {n} -1", f"normal 3 9 {n} 1001")
    x = np.array(whole.split(), float)
    assert abs(x.mean()) < 0.01 and abs(x.std() - 1.0) < 0.01
    assert abs(np.mean(x**4) - 3.0) < 0.1            # Gaussian kurtosis
    assert abs(np.corrcoef(x[:-1], x[1:])[0, 1]) < 0.01  # the pair's two halves are independent
    assert copied == whole                           # copied mid-pair: the spare travels along
