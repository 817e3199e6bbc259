#!/usr/bin/env node
// Watches a running signlocd's live stream like Foxglove does: connects with the
// @foxglove/ws-protocol client, subscribes to every advertised channel, reads everything and,
// when the server closes (or after --seconds S), prints the messages and bytes per topic.
// --topics a,b subscribes to those topics only.
//   node live_watch.js ws://HOST:PORT [--seconds S] [--topics T1,T2]
// Used by scripts/bench-live-stream (the reading client of the "with stream" runs).
"use strict";

const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");

const url = process.argv[2];
const secondsAt = process.argv.indexOf("--seconds");
const seconds = secondsAt > 0 ? Number(process.argv[secondsAt + 1]) : 0;
const topicsAt = process.argv.indexOf("--topics");
const only = topicsAt > 0 ? new Set(process.argv[topicsAt + 1].split(",")) : null;
if (!url || !url.startsWith("ws://")) {
  console.error("usage: live_watch.js ws://HOST:PORT [--seconds S] [--topics T1,T2]");
  process.exit(2);
}
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const topicOf = new Map(), stats = new Map();
client.on("advertise", (channels) => {
  for (const c of channels) {
    if (only && !only.has(c.topic)) continue;
    topicOf.set(client.subscribe(c.id), c.topic);
    stats.set(c.topic, { messages: 0, bytes: 0 });
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const s = stats.get(topicOf.get(subscriptionId));
  if (s) {
    s.messages += 1;
    s.bytes += data.byteLength;
  }
});
const report = () => {
  for (const [topic, s] of stats)
    console.log(`${topic.padEnd(26)} ${String(s.messages).padStart(6)} messages ${(s.bytes / 1024).toFixed(0).padStart(8)} KiB`);
  process.exit(0);
};
client.on("error", (e) => { console.error(`live_watch: ${url}: ${e.message || e}`); process.exit(1); });
client.on("close", report);
if (seconds > 0) setTimeout(report, seconds * 1000);
