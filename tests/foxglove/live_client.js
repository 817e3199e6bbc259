#!/usr/bin/env node
// signlocd's live stream against real clients (ctest signlocd_live_stream):
//   node live_client.js SIGNLOCD RUN_DIR SOURCE_DIR WORK_DIR
// Starts signlocd on the replay backends (RUN_DIR/log.mcap at its recorded pace, the localizer on
// RUN_DIR's map, calib and robot; its camera at 1 Hz) with `live_stream: {port: 0,
// client_buffer_kib: 64, image_rate_hz: 0.5, wait_for_clients: 2}` (every other snapshot carries
// the image; the replay starts once both clients subscribed) and connects two clients:
// - the @foxglove/ws-protocol FoxgloveClient (over the `ws` package) subscribes to every
//   advertised channel and decodes each message against the schema the channel advertised
//   (decode_mcap.js's decoders: ajv on the advertised jsonschema and on @foxglove/schemas', and
//   the advertised ros2msg definition for the CDR image); it unsubscribes from the particles
//   after three and must get no more;
// - a stalled client connects, subscribes to every channel and never reads again.
// Also: a live_stream.address that is no IP address stops signlocd with exit 1, naming it.
// Passes when: the replay runs to its end (exit 0) with no stale frame; every channel decoded;
// the image went with every other snapshot and the reading client got them (the stalled one did
// not hold it back), sized
// as the advertised calibration says; the stalled client's messages were dropped
// (client_drops > 0) with its backlog within the bound (<= 2 x (client buffer + one image));
// and the daemon's resident memory did not grow by more than 4 MB over the stall, measured from
// 5 s after it began (the daemon's own first-frame warm-up touches ~5 MB of detector memory
// in its first seconds; not asserted when SIGNLOC_SANITIZE=1: the sanitizer's allocator grows
// it anyway).
// Exit 0 = pass, 1 = fail, 77 = skipped (no node packages).
"use strict";

const fs = require("fs");
const path = require("path");
const { spawn } = require("child_process");

let WebSocket, FoxgloveClient;
try {
  WebSocket = require("ws");
  ({ FoxgloveClient } = require("@foxglove/ws-protocol"));
} catch (e) {
  console.log(`SKIP: ${e.message.split("\n")[0]} (scripts/setup runs npm ci in tests/foxglove)`);
  process.exit(77);
}
const { makeDecoders, Failure } = require("./decode_mcap.js");

const [daemon, run, src, work] = process.argv.slice(2);
if (!work) {
  console.error("usage: live_client.js SIGNLOCD RUN_DIR SOURCE_DIR WORK_DIR");
  process.exit(2);
}
const kClientBufferKib = 64;
fs.mkdirSync(work, { recursive: true });
const config = path.join(work, "onboard.yaml");
fs.writeFileSync(config, [
  "camera: {backend: replay}",
  "encoders:",
  "  - {name: left, backend: replay}",
  "  - {name: right, backend: replay}",
  "visual_odometry: {backend: replay}",
  `replay: {path: ${run}/log.mcap, speed: 1}`,
  "status_period_s: 1",
  "merge_hold_ms: 100",
  "localization:",
  `  map: ${run}/map.yaml`,
  `  calib: ${run}/calib.yaml`,
  `  robot: ${run}/robot.yaml`,
  `  sign: ${src}/data/signs/parking-e.yaml`,
  `  weights: ${src}/data/detector/perceptron.txt`,
  // The replay starts once both clients subscribed (a loaded machine delays their handshakes).
  `live_stream: {port: 0, client_buffer_kib: ${kClientBufferKib}, image_rate_hz: 0.5, wait_for_clients: 2}`,
  "",
].join("\n"));

const failures = [];
const check = (cond, what) => {
  console.log(`${cond ? "ok  " : "FAIL"} ${what}`);
  if (!cond) failures.push(what);
};

const emulator = (process.env.EMULATOR || "").split(" ").filter((s) => s);
// A listen address that is no IP address: exit 1 before any thread starts, naming it.
const badConfig = path.join(work, "bad-address.yaml");
fs.writeFileSync(badConfig, fs.readFileSync(config, "utf8").replace("{port: 0,", "{address: robot.local, port: 0,"));
const bad = require("child_process").spawnSync(emulator[0] || daemon,
  [...emulator.slice(1), ...(emulator.length ? [daemon] : []), "--config", badConfig], { encoding: "utf8" });
check(bad.status === 1 && /live_stream: robot\.local:0: not an IP address/.test(bad.stderr),
      `a bad live_stream.address is an error naming it (exit ${bad.status}: ${(bad.stderr || "").trim()})`);
const argv = [...emulator, daemon, "--config", config];
const proc = spawn(argv[0], argv.slice(1), { stdio: ["ignore", "pipe", "pipe"] });
let out = "";
proc.stdout.on("data", (d) => { out += d; });
proc.stderr.on("data", (d) => { out += d; });
const exited = new Promise((resolve) => proc.on("exit", (code) => resolve(code)));

const rssKib = () => {
  try {
    const m = /VmRSS:\s+(\d+) kB/.exec(fs.readFileSync(`/proc/${proc.pid}/status`, "utf8"));
    return m ? Number(m[1]) : 0;
  } catch (e) {
    return 0;
  }
};

async function waitForUrl() {
  for (let i = 0; i < 600; ++i) {
    const m = /live stream: (ws:\/\/\S+)/.exec(out);
    if (m) return m[1];
    await new Promise((r) => setTimeout(r, 50));
  }
  throw new Failure(`no "live stream: ws://..." line from signlocd:\n${out}`);
}

async function main() {
  const url = await waitForUrl();
  console.log(`signlocd serves ${url}`);

  // ---- the reading client --------------------------------------------------------------
  const client = new FoxgloveClient({
    ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
  });
  const channelOf = new Map();  // subscription id -> channel
  const counts = new Map();     // topic -> messages
  let decoders = null, particlesSub = null, particlesAtUnsubscribe = -1, decodeError = null;
  let calibration = null, imageSizes = new Set(), serverName = "", maxImageRange = 0;
  let lastImageNs = 0n;
  client.on("serverInfo", (info) => { serverName = info.name; });
  client.on("advertise", (channels) => {
    const schemas = new Map(), chans = new Map();
    for (const c of channels) {
      schemas.set(c.id, { name: c.schemaName, encoding: c.schemaEncoding,
                          data: new TextEncoder().encode(c.schema) });
      chans.set(c.id, { topic: c.topic, messageEncoding: c.encoding, schemaId: c.id });
      counts.set(c.topic, 0);
    }
    decoders = makeDecoders("live", schemas, chans);
    for (const c of channels) {
      const id = client.subscribe(c.id);
      channelOf.set(id, c);
      if (c.topic === "/localization/particles") particlesSub = id;
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const c = channelOf.get(subscriptionId);
    if (!c) return;
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    let value = null;
    try {
      value = decoders.get(c.id)({ data: bytes, logTime: timestamp });
    } catch (e) {
      decodeError = decodeError || e.message;
    }
    counts.set(c.topic, counts.get(c.topic) + 1);
    if (value && c.topic === "/camera/calibration") calibration = value;
    if (value && c.topic === "/camera/image") {
      imageSizes.add(`${value.width}x${value.height}`);
      lastImageNs = timestamp;
      let lo = 255, hi = 0;  // the shrunk frames have the scene's contrast (not a blank buffer)
      for (const p of value.data) { lo = Math.min(lo, p); hi = Math.max(hi, p); }
      maxImageRange = Math.max(maxImageRange, hi - lo);
    }
    if (subscriptionId === particlesSub && counts.get(c.topic) === 3) {
      client.unsubscribe(particlesSub);
      setTimeout(() => { particlesAtUnsubscribe = counts.get(c.topic); }, 1000);
    }
  });

  // ---- the stalled client --------------------------------------------------------------
  let rssAtStall = 0, rssMax = 0;
  const stalled = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  stalled.on("message", (data, isBinary) => {
    if (isBinary) return;
    const m = JSON.parse(data.toString());
    if (m.op !== "advertise") return;
    stalled.send(JSON.stringify({ op: "subscribe",
                                  subscriptions: m.channels.map((c, i) => ({ id: i, channelId: c.id })) }));
    stalled.pause();  // never reads again: the TCP window closes, the server's backlog grows
    setTimeout(() => { rssAtStall = rssKib(); }, 5000);  // after the daemon's warm-up
  });
  stalled.on("error", () => {});
  const sampler = setInterval(() => { if (rssAtStall > 0) rssMax = Math.max(rssMax, rssKib()); }, 100);

  const code = await exited;
  clearInterval(sampler);
  client.close();
  stalled.terminate();
  fs.writeFileSync(path.join(work, "signlocd.out"), out);

  // ---- verdict ------------------------------------------------------------------------
  check(code === 0 && out.includes("shutdown (end of replay)"), `signlocd ran to the end of the replay (exit ${code})`);
  const lastStatus = out.split("\n").filter((l) => l.startsWith("status ")).pop() || "";
  check(/stale_frames=0 /.test(lastStatus), "no stale frame: the stream did not slow the loop");
  check(serverName === "signlocd", `serverInfo from signlocd (${serverName})`);
  check(decoders !== null, "channels advertised");
  check(decodeError === null, `every message decodes against its advertised schema${decodeError ? ": " + decodeError : ""}`);
  for (const [topic, n] of counts) check(n > 0, `${topic}: ${n} messages`);
  check(particlesAtUnsubscribe === 3 && counts.get("/localization/particles") === 3,
        `unsubscribed /localization/particles after 3: ${counts.get("/localization/particles")} received`);
  const live = /signlocd: live clients=\d+ snapshots=(\d+) queue_drops=(\d+) sent=(\d+) client_drops=(\d+) max_buffered_kib=(\d+) images=(\d+)/.exec(out);
  check(live !== null, "signlocd reported the stream's counters at shutdown");
  if (live) {
    const [snapshots, , , clientDrops, maxBufferedKib, imageSnapshots] = live.slice(1).map(Number);
    console.log(`     ${live[0]}`);
    // The reading client is served to the end: most images (snapshots at image_rate_hz carry
    // one), the last ones among
    // them (its own buffer may overflow when the idle-priority server thread gets no CPU on a
    // loaded machine; that is the drop policy too).
    const images = counts.get("/camera/image") || 0;
    const final = /final estimate t=([0-9.]+)s/.exec(out);
    const lastSnapshotNs = BigInt(Math.round((final ? Number(final[1]) : 0) * 1e9));
    check(imageSnapshots >= snapshots / 3 && imageSnapshots <= snapshots / 2 + 1 && images >= Math.ceil(imageSnapshots / 2) &&
            lastImageNs >= lastSnapshotNs - 3000000000n,
          `the reading client got ${images} images of ${imageSnapshots} (of ${snapshots} snapshots), the last at ` +
            `${Number(lastImageNs) / 1e9} s of the replay's ${Number(lastSnapshotNs) / 1e9} s (not held back by the stalled one)`);
    check(clientDrops > 0, `the stalled client's messages were dropped (${clientDrops})`);
    const imageKib = calibration ? (calibration.width * calibration.height) / 1024 : 0;
    check(maxBufferedKib <= 2 * (kClientBufferKib + imageKib + 16),
          `the stalled client's backlog stayed bounded: ${maxBufferedKib} KiB <= 2 x (${kClientBufferKib} + ${imageKib.toFixed(0)} + 16)`);
  }
  if (calibration)
    check(imageSizes.size === 1 && imageSizes.has(`${calibration.width}x${calibration.height}`),
          `images ${[...imageSizes].join(",")} match the advertised calibration ${calibration.width}x${calibration.height}`);
  check(maxImageRange >= 128, `the images show the scene: up to ${maxImageRange} grey levels (>= 128)`);
  // Under a sanitizer the allocator's quarantine and shadow grow the RSS anyway: reported only.
  const rssWhat = `resident memory after the stall: ${rssAtStall} kB -> at most ${rssMax} kB (<= +4096 kB)`;
  if (process.env.SIGNLOC_SANITIZE === "1") console.log(`info ${rssWhat} (sanitizer build: not asserted)`);
  else check(rssAtStall > 0 && rssMax - rssAtStall <= 4096, rssWhat);
  if (failures.length > 0) {
    console.log(`signlocd output (${path.join(work, "signlocd.out")}):\n${out.split("\n").slice(-15).join("\n")}`);
    process.exit(1);
  }
}

main().catch((e) => {
  console.error(`live_client: FAIL: ${e.message}`);
  proc.kill("SIGKILL");
  process.exit(1);
});
