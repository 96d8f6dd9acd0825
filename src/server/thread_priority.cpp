#include "server/thread_priority.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace flowput::server {

namespace {
id_t this_tid() { return static_cast<id_t>(::syscall(SYS_gettid)); }
}  // namespace

std::string set_this_thread_nice(int nice) {
  if (nice < 0 || nice > 19) return "niceness " + std::to_string(nice) + " is outside 0..19";
  if (nice <= this_thread_nice()) return {};  // already as low or lower: never raised here
  if (::setpriority(PRIO_PROCESS, this_tid(), nice) != 0) return std::string("setpriority: ") + std::strerror(errno);
  return {};
}

int this_thread_nice() {
  errno = 0;
  const int n = ::getpriority(PRIO_PROCESS, this_tid());
  return errno == 0 ? n : 0;
}

}  // namespace flowput::server
