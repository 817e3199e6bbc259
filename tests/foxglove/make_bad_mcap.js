#!/usr/bin/env node
// Writes MCAP files that decode_mcap.js must reject (run_decode.sh checks that it does), so the
// decoding test can fail:
//   node make_bad_mcap.js DIR   -> DIR/missing_field.mcap  (a PoseInFrame without frame_id)
//                                  DIR/wrong_schema.mcap   (an embedded schema of another shape)
//                                  DIR/bad_image.mcap      (an Image whose data is too short)
"use strict";

const fs = require("fs");
const path = require("path");
const { McapWriter } = require("@mcap/core");
const published = require("@foxglove/schemas/jsonschema");

function fileWritable(file) {
  const fd = fs.openSync(file, "w");
  let position = 0n;
  return {
    close: () => fs.closeSync(fd),
    writable: {
      position: () => position,
      write: async (buffer) => {
        fs.writeSync(fd, buffer);
        position += BigInt(buffer.byteLength);
      },
    },
  };
}

async function writeOne(file, schemaName, encoding, schemaText, messageEncoding, payload) {
  const out = fileWritable(file);
  const writer = new McapWriter({ writable: out.writable });
  await writer.start({ profile: "", library: "signloc make_bad_mcap" });
  const schemaId = await writer.registerSchema({
    name: schemaName,
    encoding,
    data: new TextEncoder().encode(schemaText),
  });
  const channelId = await writer.registerChannel({
    topic: "/bad",
    schemaId,
    messageEncoding,
    metadata: new Map(),
  });
  await writer.addMessage({ channelId, sequence: 0, logTime: 1000n, publishTime: 1000n, data: payload });
  await writer.end();
  out.close();
}

/// A little-endian CDR sensor_msgs/msg/Image (mono8, 4 x 2) with only `dataBytes` data bytes.
function imageCdr(dataBytes) {
  const parts = [];
  let size = 4;
  const u32 = (v) => {
    while (size % 4) (parts.push(Buffer.alloc(1)), ++size);
    const b = Buffer.alloc(4);
    b.writeUInt32LE(v);
    parts.push(b);
    size += 4;
  };
  const str = (s) => {
    u32(s.length + 1);
    parts.push(Buffer.from(s + "\0"));
    size += s.length + 1;
  };
  parts.push(Buffer.from([0, 1, 0, 0]));
  u32(0); // stamp.sec
  u32(1000); // stamp.nanosec
  str("camera");
  u32(2); // height
  u32(4); // width
  str("mono8");
  parts.push(Buffer.from([0])); // is_bigendian
  ++size;
  u32(4); // step
  u32(dataBytes);
  parts.push(Buffer.alloc(dataBytes, 128));
  return new Uint8Array(Buffer.concat(parts));
}

const IMAGE_MSG = `std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
`;

async function main() {
  const dir = process.argv[2];
  const pose = { position: { x: 1, y: 2, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } };
  const json = (v) => new TextEncoder().encode(JSON.stringify(v));
  await writeOne(path.join(dir, "missing_field.mcap"), "foxglove.PoseInFrame", "jsonschema",
                 JSON.stringify(published.PoseInFrame), "json",
                 json({ timestamp: { sec: 0, nsec: 1000 }, pose }));
  const renamed = JSON.parse(JSON.stringify(published.PoseInFrame));
  renamed.properties.frame = renamed.properties.frame_id;
  delete renamed.properties.frame_id;
  renamed.required = renamed.required.map((r) => (r === "frame_id" ? "frame" : r));
  await writeOne(path.join(dir, "wrong_schema.mcap"), "foxglove.PoseInFrame", "jsonschema",
                 JSON.stringify(renamed), "json",
                 json({ timestamp: { sec: 0, nsec: 1000 }, frame: "map", pose }));
  await writeOne(path.join(dir, "bad_image.mcap"), "sensor_msgs/msg/Image", "ros2msg", IMAGE_MSG,
                 "cdr", imageCdr(5));
}

main().catch((e) => {
  console.error(`make_bad_mcap: ${e.stack}`);
  process.exit(1);
});
