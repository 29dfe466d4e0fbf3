"""Write unity_env/wire/api4_communicator_objects.txtpb: ML-Agents 0.4's protocol definitions, read
from the generated modules of ``unityagents`` 0.4.0 (the Python side of ML-Agents 0.4.0b).

Why the definitions are vendored rather than installed: ``unityagents`` 0.4.0 pins TensorFlow 1.7
and Python 3.6, so it cannot be a dependency; its ``communicator_objects/*_pb2.py`` were made by
protoc 3.x and embed each ``.proto`` file as a serialized ``FileDescriptorProto``. This script
takes those (the old modules are read, never run) and writes them as one ``FileDescriptorSet`` in
protobuf's text format, which is what ``.proto`` files compile to and what a reader can check
field by field. Run it once, by hand, when the definitions need checking again::

    pip download --no-deps -d /tmp/ua unityagents==0.4.0
    python scripts/vendor_api4_protocol.py /tmp/ua/unityagents-0.4.0-py3-none-any.whl
"""

from __future__ import annotations

import sys
import zipfile
from pathlib import Path

from google.protobuf import descriptor_pb2, text_format

from unity_env.wire.api1 import serialized_descriptor

TARGET = (
    Path(__file__).resolve().parents[1] / "unity_env" / "wire" / "api4_communicator_objects.txtpb"
)
HEADER = """\
# ML-Agents 0.4 (communication version "API-4"): the communicator_objects/*.proto files of
# ML-Agents 0.4.0b, as the FileDescriptorSet protoc makes of them, in protobuf's text format.
# Taken from the generated modules of unityagents 0.4.0 (PyPI) by
# scripts/vendor_api4_protocol.py; do not edit by hand. ML-Agents is (c) Unity Technologies,
# Apache License 2.0.
"""


def main(wheel: str) -> int:
    files = descriptor_pb2.FileDescriptorSet()
    with zipfile.ZipFile(wheel) as archive:
        names = sorted(
            n for n in archive.namelist()
            if n.startswith("communicator_objects/") and n.endswith("_pb2.py")
        )  # fmt: skip
        for name in names:
            serialized = serialized_descriptor(archive.read(name).decode("utf-8"))
            if serialized is None:
                raise SystemExit(f"{name} has no serialized descriptor")
            files.file.add().MergeFromString(serialized)
    TARGET.write_text(HEADER + text_format.MessageToString(files))
    print(f"{TARGET}: {len(files.file)} files")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
