// bench/web/web_bench.cpp opens ten of these: each notes, per event, the time from the server's
// publish (publish_unix_ns) and from the pipeline's end (ready_unix_ns) to this page's callback.
import { FlowPut, nowUnixNs } from "/flowput.js";
const bench = { ready: false, publish_ms: [], ready_ms: [], date_ms: [], kinds: {} };
window.bench = bench;
const fp = await FlowPut.connect();
fp.onEvent((e) => {
  const now = nowUnixNs();
  if (e.sequence === "0") return;  // initial state: not a live event
  bench.publish_ms.push(Number(now - BigInt(e.publish_unix_ns)) / 1e6);
  bench.ready_ms.push(Number(now - BigInt(e.ready_unix_ns)) / 1e6);
  // The same against Date.now() (the system clock itself, whole milliseconds: 0.5 ms low on average).
  bench.date_ms.push(Date.now() - Number(BigInt(e.publish_unix_ns) / 1000000n));
  const k = e.touch ? "touch" : Object.keys(e).find((x) => x.startsWith("object_"));
  bench.kinds[k] = (bench.kinds[k] || 0) + 1;
});
await fp.subscribe({ objects: true, touches: true, layout: false, initial_state: false });
bench.ready = true;
document.body.textContent = "subscribed";
