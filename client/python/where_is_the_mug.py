#!/usr/bin/python3
"""Example semmap client in Python: stream a few frames, ask where the mug is.

Proof that the gRPC API serves other languages. It needs only Debian's
python3-grpcio and python3-grpc-tools (no numpy, no imaging library): the
frames' PNG files are sent as they are (ColorImage.PNG, DepthImage.PNG_U16)
and the server decodes them.

    /usr/bin/python3 client/python/where_is_the_mug.py \
        --server 127.0.0.1:50051 --data out/demo/test --frames 20

--data is a TUM-layout folder (rgb.txt, depth.txt, groundtruth.txt and our
camera.txt, as `semmap synth` writes). When it holds objects.csv (synthetic
ground truth) every answer is printed beside the nearest true object.

The Python stubs are generated from proto/semmap/v1 at start-up (Debian's
protoc with grpc_python_plugin, else grpc_tools.protoc) into --stubs
(default: a temporary folder), so they always match the server's API. Note: `python3` from pyenv cannot import Debian's
grpcio; run this with /usr/bin/python3.
"""

import argparse
import bisect
import csv
import math
import os
import secrets
import shutil
import struct
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_PROTO_DIR = os.path.normpath(os.path.join(HERE, "..", "..", "proto"))
TUM_DEPTH_UNITS_PER_M = 5000.0
MAX_TIME_DIFFERENCE_S = 0.02


def generate_stubs(proto_dir, out_dir):
    """Generates the semmap.v1 Python stubs into out_dir.

    Debian 12's python3-grpc-tools bundles protoc 3.5, which predates proto3
    `optional` (MapOptions uses it), so the system protoc (3.21, package
    protobuf-compiler) with Debian's grpc_python_plugin (protobuf-compiler-grpc)
    is preferred; grpc_tools.protoc is the fallback for newer grpc_tools.
    """
    os.makedirs(out_dir, exist_ok=True)
    protos = ["semmap/v1/types.proto", "semmap/v1/mapping_service.proto"]
    plugin = shutil.which("grpc_python_plugin")
    protoc = shutil.which("protoc")
    if protoc and plugin:
        cmd = [protoc, "--plugin=protoc-gen-grpc_python=" + plugin]
    else:
        cmd = [sys.executable, "-m", "grpc_tools.protoc"]
    cmd += ["-I", proto_dir, "--python_out=" + out_dir, "--grpc_python_out=" + out_dir] + protos
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError("protoc failed: " + result.stderr.strip())
    sys.path.insert(0, out_dir)


def png_size(path):
    """(width, height) from a PNG's IHDR chunk."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise ValueError(path + " is not a PNG file")
    return struct.unpack(">II", head[16:24])


def read_list(path):
    """A TUM list file: [(timestamp, rest-of-line fields)]."""
    rows = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            fields = line.split()
            rows.append((float(fields[0]), fields[1:]))
    rows.sort(key=lambda r: r[0])
    return rows


def nearest(rows, stamps, t):
    i = bisect.bisect_left(stamps, t)
    best = None
    for j in (i - 1, i):
        if 0 <= j < len(rows) and (best is None or abs(rows[j][0] - t) < abs(rows[best][0] - t)):
            best = j
    if best is None or abs(rows[best][0] - t) > MAX_TIME_DIFFERENCE_S:
        return None
    return rows[best]


def read_tum(data_dir, max_frames):
    """Associated (timestamp, rgb path, depth path, pose) tuples, evenly spaced."""
    rgb = read_list(os.path.join(data_dir, "rgb.txt"))
    depth = read_list(os.path.join(data_dir, "depth.txt"))
    poses = read_list(os.path.join(data_dir, "groundtruth.txt"))
    rgb_t = [r[0] for r in rgb]
    pose_t = [r[0] for r in poses]
    frames = []
    for t, fields in depth:
        c = nearest(rgb, rgb_t, t)
        pose = nearest(poses, pose_t, t)
        if c is None or pose is None:
            continue
        frames.append((t, os.path.join(data_dir, c[1][0]), os.path.join(data_dir, fields[0]),
                       [float(v) for v in pose[1][:7]]))
    if not frames:
        raise ValueError(data_dir + ": no frames with colour, depth and pose")
    if max_frames < len(frames):
        step = len(frames) / max_frames
        frames = [frames[int(i * step)] for i in range(max_frames)]
    return frames


def read_camera(data_dir):
    """camera.txt: 'width height fx fy cx cy [k1 k2 p1 p2 k3]'."""
    with open(os.path.join(data_dir, "camera.txt")) as f:
        for line in f:
            line = line.strip()
            if line and not line.startswith("#"):
                v = line.split()
                return int(v[0]), int(v[1]), [float(x) for x in v[2:]]
    raise ValueError(data_dir + "/camera.txt has no camera line")


def read_truth(data_dir):
    path = os.path.join(data_dir, "objects.csv")
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [(row.get("instance", "?"), row["class"], (float(row["cx"]), float(row["cy"]), float(row["cz"])))
                for row in csv.DictReader(f)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--server", default="127.0.0.1:50051", help="semmap-server address")
    parser.add_argument("--data", required=True, help="TUM-layout folder with camera.txt")
    parser.add_argument("--frames", type=int, default=20, help="frames to stream (evenly spaced)")
    parser.add_argument("--model", default="", help="model name (default: the server's only model)")
    parser.add_argument("--class", dest="class_name", default="mug", help="what to look for")
    parser.add_argument("--voxel-size", type=float, default=0.0, help="voxel size in metres (0 = server default)")
    parser.add_argument("--max-range", type=float, default=0.0,
                        help="pixels deeper than this are not fused, metres (0 = server default)")
    parser.add_argument("--answers", type=int, default=10, help="at most this many answers, best first")
    parser.add_argument("--min-confidence", type=float, default=None,
                        help="with a calibrated model: drop answers below this confidence (server default 0.5)")
    parser.add_argument("--all", action="store_true",
                        help="with a calibrated model: every object, ranked by confidence")
    parser.add_argument("--stubs", default="", help="folder for the generated stubs (default: temporary)")
    parser.add_argument("--proto-dir", default=DEFAULT_PROTO_DIR, help="folder holding semmap/v1/*.proto")
    parser.add_argument("--tls-ca", default="", help="PEM CA that signed the server's certificate: use TLS")
    parser.add_argument("--tls-cert", default="", help="PEM client certificate for mutual TLS (with --tls-key)")
    parser.add_argument("--tls-key", default="", help="PEM private key of --tls-cert")
    parser.add_argument("--token-file", default="",
                        help="file holding the bearer token (default: the SEMMAP_TOKEN environment variable)")
    args = parser.parse_args()
    if bool(args.tls_cert) != bool(args.tls_key) or (args.tls_cert and not args.tls_ca):
        sys.exit("--tls-cert and --tls-key go together and need --tls-ca")
    token = os.environ.get("SEMMAP_TOKEN", "")
    if args.token_file:
        with open(args.token_file) as f:
            token = f.read().strip()
    # Sent with every call; without a token the server (if it has --auth-tokens) says UNAUTHENTICATED.
    metadata = [("authorization", "Bearer " + token)] if token else None

    generate_stubs(args.proto_dir, args.stubs or tempfile.mkdtemp(prefix="semmap-py-"))
    import grpc  # noqa: E402  (after the stubs exist)
    from semmap.v1 import mapping_service_pb2 as pb
    from semmap.v1 import mapping_service_pb2_grpc as pb_grpc
    from semmap.v1 import types_pb2 as types

    max_bytes = 64 << 20
    channel_options = [("grpc.max_send_message_length", max_bytes), ("grpc.max_receive_message_length", max_bytes)]
    if args.tls_ca:
        def read(path):
            with open(path, "rb") as f:
                return f.read()
        credentials = grpc.ssl_channel_credentials(
            root_certificates=read(args.tls_ca),
            private_key=read(args.tls_key) if args.tls_key else None,
            certificate_chain=read(args.tls_cert) if args.tls_cert else None)
        channel = grpc.secure_channel(args.server, credentials, options=channel_options)
    else:
        channel = grpc.insecure_channel(args.server, options=channel_options)
    grpc.channel_ready_future(channel).result(timeout=10)
    stub = pb_grpc.MappingServiceStub(channel)

    model = args.model
    if not model:
        models = stub.ListModels(pb.ListModelsRequest(), timeout=10, metadata=metadata).models
        if len(models) != 1:
            sys.exit("the server has %d models; name one with --model" % len(models))
        model = models[0].name
    # The session id is chosen before the call and sent as x-semmap-session
    # with every call of the session, so a proxy hashing on it routes the
    # creation and the later calls to one replica (docs/operations.md).
    session_id = "s" + secrets.token_hex(16)
    session_metadata = (metadata or []) + [("x-semmap-session", session_id)]
    request = pb.CreateSessionRequest(model=model, session_id=session_id)
    if args.voxel_size > 0:
        request.map_options.voxel_size_m = args.voxel_size
    if args.max_range > 0:
        request.map_options.max_range_m = args.max_range
    session = stub.CreateSession(request, timeout=10, metadata=session_metadata)
    print("created session %s (model %s v%d, voxel %.3f m)" % (
        session.session_id, session.model, session.model_version, session.voxel_size_m))

    width, height, k = read_camera(args.data)
    frames = read_tum(args.data, args.frames)

    def requests():
        for seq, (t, rgb_path, depth_path, pose) in enumerate(frames):
            for path in (rgb_path, depth_path):
                if png_size(path) != (width, height):
                    raise ValueError("%s is %dx%d, camera.txt says %dx%d" % ((path,) + png_size(path) + (width, height)))
            frame = types.Frame(timestamp_s=t, name=os.path.basename(depth_path))
            with open(rgb_path, "rb") as f:
                frame.color.CopyFrom(types.ColorImage(encoding=types.ColorImage.PNG, width=width, height=height,
                                                      data=f.read()))
            with open(depth_path, "rb") as f:
                frame.depth.CopyFrom(types.DepthImage(encoding=types.DepthImage.PNG_U16, width=width, height=height,
                                                      units_per_m=TUM_DEPTH_UNITS_PER_M, data=f.read()))
            frame.intrinsics.CopyFrom(types.CameraIntrinsics(width=width, height=height, fx=k[0], fy=k[1], cx=k[2],
                                                             cy=k[3], distortion=k[4:9] if len(k) >= 9 else []))
            tx, ty, tz, qx, qy, qz, qw = pose
            frame.T_W_C.translation.CopyFrom(types.Vec3(x=tx, y=ty, z=tz))
            frame.T_W_C.rotation.CopyFrom(types.Quaternion(x=qx, y=qy, z=qz, w=qw))
            yield pb.FrameRequest(session_id=session.session_id, sequence=seq, frame=frame)

    fused = 0
    for ack in stub.StreamFrames(requests(), timeout=600, metadata=session_metadata):
        if ack.code != 0:
            print("frame %d: error %d: %s" % (ack.sequence, ack.code, ack.message))
            continue
        fused += 1 if ack.fused else 0
        print("frame %d fused %s: %d points, label %.1f ms, fuse %.1f ms" % (
            ack.sequence, ack.fused, ack.points_fused, ack.timings.label_ms, ack.timings.fuse_ms))
    print("streamed %d frames, %d fused" % (len(frames), fused))

    by_class = pb.ObjectsByClass(class_name=args.class_name, max_results=args.answers, all=args.all)
    if args.min_confidence is not None:
        by_class.min_confidence = args.min_confidence
    query = pb.QueryObjectsRequest(session_id=session.session_id, by_class=by_class)
    answer = stub.QueryObjects(query, timeout=30, metadata=session_metadata)
    objects = answer.objects
    if not answer.calibrated:
        print("no object calibration for this model: answers ranked by belief, none dropped")
    truth = [t for t in read_truth(args.data) if t[1].lower() == args.class_name.lower()]
    print("where is the %s? %d answer%s" % (args.class_name, len(objects), "" if len(objects) == 1 else "s"))
    for i, o in enumerate(objects):
        c = (o.centroid_W.x, o.centroid_W.y, o.centroid_W.z)
        line = "  %s #%d at (%.3f, %.3f, %.3f) m, %d voxels, belief %.2f, confidence %s, %d views, last seen #%d at %.2f s" % (
            o.class_name, i + 1, c[0], c[1], c[2], o.voxel_count, o.mean_belief,
            "%.2f" % o.confidence if o.HasField("confidence") else "-", o.views, o.last_seen_sequence,
            o.last_seen_time_s)
        if truth:
            tid, _, tc = min(truth, key=lambda t: math.dist(t[2], c))
            line += "; true %s %s at (%.3f, %.3f, %.3f), error %.1f cm" % (
                args.class_name, tid, tc[0], tc[1], tc[2], 100 * math.dist(tc, c))
        print(line)
    stub.CloseSession(pb.CloseSessionRequest(session_id=session.session_id), timeout=10,
                      metadata=session_metadata)
    print("closed session %s" % session.session_id)
    return 0 if objects else 1


if __name__ == "__main__":
    sys.exit(main())
