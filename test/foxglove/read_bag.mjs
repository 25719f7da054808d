// Read a rosbag2 MCAP file as Foxglove does, with Foxglove's own TypeScript libraries:
// an indexed read of every message (@mcap/core, @mcap/nodejs, zstd/lz4 from @mcap/support),
// each decoded with the bag's own ros2msg schema (@foxglove/rosmsg parses it,
// @foxglove/rosmsg2-serialization deserialises the CDR). Prints one JSON line:
// {"counts": {topic: n}, "decoded": n, "wrench": [[sec, nanosec, force.x, torque.z], ...]}.
import { McapIndexedReader } from '@mcap/core';
import { FileHandleReadable } from '@mcap/nodejs';
import { loadDecompressHandlers } from '@mcap/support';
import { parse } from '@foxglove/rosmsg';
import { MessageReader } from '@foxglove/rosmsg2-serialization';
import { open } from 'node:fs/promises';

const handle = await open(process.argv[2], 'r');
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers: await loadDecompressHandlers(),
});
const decoders = new Map();
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  if (schema.encoding !== 'ros2msg' || channel.messageEncoding !== 'cdr') {
    throw new Error(`${channel.topic}: ${schema.encoding} / ${channel.messageEncoding}`);
  }
  const text = new TextDecoder().decode(schema.data);
  decoders.set(id, new MessageReader(parse(text, { ros2: true })));
}
const counts = {};
const wrench = [];
let decoded = 0;
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  const msg = decoders.get(message.channelId).readMessage(message.data);
  decoded += 1;
  counts[channel.topic] = (counts[channel.topic] ?? 0) + 1;
  if (channel.topic === '/wrench') {
    wrench.push([msg.header.stamp.sec, msg.header.stamp.nanosec, msg.wrench.force.x,
                 msg.wrench.torque.z]);
  }
}
await handle.close();
console.log(JSON.stringify({ counts, decoded, wrench }));
