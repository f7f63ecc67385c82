#!/usr/bin/python3
"""ctest: the Python example client against a real semmap-server.

Makes a small synthetic sequence and a small forest with the `semmap` CLI,
starts semmap-server on 127.0.0.1 (a free port), runs
client/python/where_is_the_mug.py against it and checks that every frame
was fused, that the mug query answered with a position within 15 cm of a true mug (among the 10 best answers),
and that the server shut down cleanly on SIGINT. Exits 77 (skipped) when
this Python cannot import grpc or grpc_tools.
"""

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import time

SKIP = 77


def run(cmd, **kw):
    print("+ " + " ".join(cmd), flush=True)
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def main():
    ap = argparse.ArgumentParser()
    for name in ("--semmap", "--server", "--example", "--proto-dir", "--work-dir"):
        ap.add_argument(name, required=True)
    ap.add_argument("--certs-script", default="",
                    help="with it: TLS and tokens (certificates made by this script at test time)")
    a = ap.parse_args()
    try:
        import grpc  # noqa: F401
        import grpc_tools  # noqa: F401
    except ImportError as e:
        print("skipping: %s cannot import grpc / grpc_tools (%s); install python3-grpcio python3-grpc-tools"
              % (sys.executable, e))
        return SKIP

    shutil.rmtree(a.work_dir, ignore_errors=True)
    os.makedirs(os.path.join(a.work_dir, "models"))
    data = os.path.join(a.work_dir, "scene")
    frames = 12
    run([a.semmap, "synth", "--out", data, "--seed", "5", "--frames", str(frames), "--width", "320",
         "--height", "240", "--objects", "6"])
    run([a.semmap, "train", "--data", data, "--out", os.path.join(a.work_dir, "models", "tiny.forest"),
         "--trees", "2", "--max-depth", "10", "--candidates", "60", "--pixels", "600", "--min-support", "20",
         "--quiet"])

    server_args = [a.server, "--listen", "127.0.0.1:0", "--metrics-listen", "off", "--model-dir",
                   os.path.join(a.work_dir, "models")]
    client_args = []
    env = dict(os.environ)
    env.pop("SEMMAP_TOKEN", None)
    if a.certs_script:
        certs = os.path.join(a.work_dir, "certs")
        run([a.certs_script, certs])
        tokens = os.path.join(a.work_dir, "tokens.txt")
        with open(tokens, "w") as f:
            f.write("python-client-token-0123456789 robots\n")
        server_args += ["--tls-cert", os.path.join(certs, "server.crt"), "--tls-key",
                        os.path.join(certs, "server.key"), "--auth-tokens", tokens]
        client_args = ["--tls-ca", os.path.join(certs, "ca.crt")]
    log_path = os.path.join(a.work_dir, "server.log")
    log = open(log_path, "w")
    server = subprocess.Popen(server_args, stdout=log, stderr=subprocess.STDOUT)
    try:
        address = None
        for _ in range(150):
            m = re.search(r"serving on (127\.0\.0\.1:\d+)", open(log_path).read())
            if m:
                address = m.group(1)
                break
            if server.poll() is not None:
                break
            time.sleep(0.2)
        if not address:
            print(open(log_path).read())
            print("FAIL: semmap-server did not start")
            return 1
        example = [sys.executable, a.example, "--server", address, "--data", data, "--frames", str(frames),
                   "--max-range", "1.5", "--proto-dir", a.proto_dir, "--stubs",
                   os.path.join(a.work_dir, "stubs")] + client_args
        failures = []
        if a.certs_script:
            # Without the token the server refuses the first call.
            refused = subprocess.run(example, capture_output=True, text=True, timeout=240, env=env)
            if refused.returncode == 0 or "UNAUTHENTICATED" not in refused.stderr:
                failures.append("a client without a token was not refused (rc %d): %s"
                                % (refused.returncode, refused.stderr[-500:]))
            env["SEMMAP_TOKEN"] = "python-client-token-0123456789"
        result = subprocess.run(example, capture_output=True, text=True, timeout=240, env=env)
        print(result.stdout)
        print(result.stderr, file=sys.stderr)
        if result.returncode != 0:
            failures.append("the example exited with %d" % result.returncode)
        if "streamed %d frames, %d fused" % (frames, frames) not in result.stdout:
            failures.append("not every frame was fused")
        errors = [float(e) for e in re.findall(r"error ([0-9.]+) cm", result.stdout)]
        if not errors:
            failures.append("no mug answer with a ground-truth comparison")
        elif min(errors) > 15.0:  # a mug is ~10 cm across; 2 cm voxels
            failures.append("the best mug answer is %.1f cm from a true mug" % min(errors))
    finally:
        server.send_signal(signal.SIGINT)
        try:
            rc = server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            rc = -1
        log.close()
    if rc != 0:
        failures.append("semmap-server exited with %d after SIGINT" % rc)
    for f in failures:
        print("FAIL: " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
