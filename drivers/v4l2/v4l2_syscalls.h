// The system-call seam of the V4L2 backend: every call the backend makes into the kernel
// (open, close, ioctl, mmap, munmap, poll, and listing /dev/video*) goes through a
// V4l2Syscalls. KernelV4l2Syscalls() calls the kernel; FakeV4l2 (fake_v4l2.h) implements the
// V4L2 semantics in memory so the backend can be tested where no device exists.
//
// The calls have POSIX semantics: -1 (MAP_FAILED for Mmap) with errno set on failure.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace footscan {

class V4l2Syscalls {
 public:
  virtual ~V4l2Syscalls() = default;
  virtual int Open(const std::string& path, int flags) = 0;
  virtual int Close(int fd) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* Mmap(size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int Munmap(void* address, size_t length) = 0;
  virtual int Poll(pollfd* fds, nfds_t count, int timeout_ms) = 0;
  // Video device nodes present now ("/dev/video0", ...), sorted.
  virtual std::vector<std::string> ListDevices() = 0;
};

// The real kernel (retries ioctls interrupted by signals, EINTR).
std::shared_ptr<V4l2Syscalls> KernelV4l2Syscalls();

}  // namespace footscan
