#pragma once
// Scheduling priority of the server's own threads. The background thread (projectability and
// layout) and the render thread are not latency-critical (§8.1: "not on the frame path"); on a
// machine with few cores they compete with the frame thread and with event delivery (gRPC's
// threads, the clients), so they run at a higher niceness: the scheduler gives them the cores
// only when the latency-critical threads do not want them, and they never preempt those.
#include <string>

namespace flowput::server {

// Sets the calling thread's niceness (Linux: per thread, setpriority(PRIO_PROCESS, gettid())),
// 0..19, raised only (a thread may always lower its own priority; raising it back needs
// CAP_SYS_NICE). Returns an empty string, or why it could not (the thread then runs as it was).
std::string set_this_thread_nice(int nice);
// The calling thread's niceness now.
int this_thread_nice();

}  // namespace flowput::server
