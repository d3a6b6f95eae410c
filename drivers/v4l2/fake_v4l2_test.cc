// FakeV4l2 must behave like a videobuf2 UVC device where the backend can observe it; these
// tests pin the semantics the backend relies on (errno values as the kernel returns them).
#include "drivers/v4l2/fake_v4l2.h"

#include <errno.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>

#include <chrono>
#include <cstring>
#include <thread>

namespace footscan {
namespace {

class FakeV4l2Test : public ::testing::Test {
 protected:
  void SetUp() override {
    FakeV4l2CameraSpec spec;
    spec.frame_rates_hz = {200.0};
    fake_.AddCamera(spec);
    FakeV4l2CameraSpec meta;
    meta.path = "/dev/video1";
    meta.capture = false;
    fake_.AddCamera(meta);
    fd_ = fake_.Open("/dev/video0", O_RDWR | O_NONBLOCK);
    ASSERT_GE(fd_, 0);
  }

  int Ioctl(unsigned long request, void* arg) {
    errno = 0;
    return fake_.Ioctl(fd_, request, arg);
  }
  v4l2_buffer Buffer(uint32_t index) {
    v4l2_buffer b{};
    b.index = index;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    return b;
  }
  uint32_t RequestBuffers(uint32_t count) {
    v4l2_requestbuffers request{};
    request.count = count;
    request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    request.memory = V4L2_MEMORY_MMAP;
    EXPECT_EQ(Ioctl(VIDIOC_REQBUFS, &request), 0) << std::strerror(errno);
    return request.count;
  }

  FakeV4l2 fake_;
  int fd_ = -1;
};

TEST_F(FakeV4l2Test, CapabilitiesAndFormats) {
  v4l2_capability cap{};
  ASSERT_EQ(Ioctl(VIDIOC_QUERYCAP, &cap), 0);
  EXPECT_STREQ(reinterpret_cast<char*>(cap.driver), "uvcvideo");
  EXPECT_TRUE(cap.device_caps & V4L2_CAP_VIDEO_CAPTURE);
  std::vector<uint32_t> fourccs;
  for (uint32_t i = 0;; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Ioctl(VIDIOC_ENUM_FMT, &desc) != 0) {
      EXPECT_EQ(errno, EINVAL);
      break;
    }
    fourccs.push_back(desc.pixelformat);
  }
  EXPECT_EQ(fourccs,
            (std::vector<uint32_t>{V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG}));
  const int meta = fake_.Open("/dev/video1", O_RDWR);
  ASSERT_EQ(fake_.Ioctl(meta, VIDIOC_QUERYCAP, &cap), 0);
  EXPECT_FALSE(cap.device_caps & V4L2_CAP_VIDEO_CAPTURE);
  EXPECT_EQ(fake_.Open("/dev/video7", O_RDWR), -1);
  EXPECT_EQ(errno, ENOENT);
}

TEST_F(FakeV4l2Test, SetFormatAdjustsInsteadOfFailing) {
  v4l2_format format{};
  format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  format.fmt.pix.pixelformat = V4L2_PIX_FMT_RGB565;  // not offered
  format.fmt.pix.width = 330;
  format.fmt.pix.height = 250;
  ASSERT_EQ(Ioctl(VIDIOC_S_FMT, &format), 0);
  EXPECT_EQ(format.fmt.pix.pixelformat, V4L2_PIX_FMT_GREY);
  EXPECT_EQ(format.fmt.pix.width, 320u);
  EXPECT_EQ(format.fmt.pix.height, 240u);
  EXPECT_EQ(format.fmt.pix.sizeimage, 320u * 240u);
  v4l2_format current{};
  current.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ASSERT_EQ(Ioctl(VIDIOC_G_FMT, &current), 0);
  EXPECT_EQ(current.fmt.pix.width, 320u);
  format.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  EXPECT_EQ(Ioctl(VIDIOC_S_FMT, &format), -1);
  EXPECT_EQ(errno, EINVAL);
}

TEST_F(FakeV4l2Test, BufferQueueStates) {
  v4l2_buffer early = Buffer(0);
  EXPECT_EQ(Ioctl(VIDIOC_QBUF, &early), -1);  // no buffers yet
  EXPECT_EQ(errno, EINVAL);
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  EXPECT_EQ(Ioctl(VIDIOC_STREAMON, &type), -1);  // STREAMON without buffers
  EXPECT_EQ(errno, EINVAL);

  EXPECT_EQ(RequestBuffers(1), 2u);  // adjusted up to the minimum
  EXPECT_EQ(RequestBuffers(100), 32u);
  ASSERT_EQ(RequestBuffers(3), 3u);
  v4l2_buffer b = Buffer(0);
  ASSERT_EQ(Ioctl(VIDIOC_QUERYBUF, &b), 0);
  void* memory = fake_.Mmap(b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
  ASSERT_NE(memory, MAP_FAILED);
  EXPECT_EQ(fake_.mapped_buffers("/dev/video0"), 1);
  v4l2_requestbuffers free_request{};  // count 0: would free mapped memory
  free_request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  free_request.memory = V4L2_MEMORY_MMAP;
  EXPECT_EQ(Ioctl(VIDIOC_REQBUFS, &free_request), -1);
  EXPECT_EQ(errno, EBUSY);

  ASSERT_EQ(Ioctl(VIDIOC_QBUF, &b), 0);
  EXPECT_EQ(Ioctl(VIDIOC_QBUF, &b), -1);  // queued twice
  EXPECT_EQ(errno, EINVAL);
  v4l2_buffer out = Buffer(0);
  ASSERT_EQ(Ioctl(VIDIOC_STREAMON, &type), 0);
  EXPECT_EQ(Ioctl(VIDIOC_DQBUF, &out), -1);  // nothing done yet, non-blocking
  EXPECT_EQ(errno, EAGAIN);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // > 1/200 s
  ASSERT_EQ(Ioctl(VIDIOC_DQBUF, &out), 0);
  EXPECT_EQ(out.index, 0u);
  EXPECT_EQ(out.sequence, 0u);
  EXPECT_EQ(out.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC);
  EXPECT_EQ(out.bytesused, 640u * 480u);
  EXPECT_EQ(static_cast<uint8_t*>(memory)[1], 1);       // pattern x + 2y + 3 seq at (1, 0)
  EXPECT_EQ(Ioctl(VIDIOC_REQBUFS, &free_request), -1);  // streaming
  EXPECT_EQ(errno, EBUSY);
  // Frames arriving without a queued buffer are dropped; the sequence keeps counting.
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  ASSERT_EQ(Ioctl(VIDIOC_QBUF, &out), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(Ioctl(VIDIOC_DQBUF, &out), 0);
  EXPECT_GT(out.sequence, 2u);
  ASSERT_EQ(Ioctl(VIDIOC_STREAMOFF, &type), 0);
  EXPECT_EQ(Ioctl(VIDIOC_DQBUF, &out), -1);
  EXPECT_EQ(errno, EINVAL);
  EXPECT_EQ(fake_.Munmap(memory, b.length), 0);
  EXPECT_EQ(Ioctl(VIDIOC_REQBUFS, &free_request), 0);
}

TEST_F(FakeV4l2Test, PollAndUnplug) {
  pollfd fds{fd_, POLLIN, 0};
  EXPECT_EQ(fake_.Poll(&fds, 1, 0), 1);
  EXPECT_TRUE(fds.revents & POLLERR);  // not streaming
  ASSERT_EQ(RequestBuffers(2), 2u);
  for (uint32_t i = 0; i < 2; ++i) {
    v4l2_buffer b = Buffer(i);
    ASSERT_EQ(Ioctl(VIDIOC_QBUF, &b), 0);
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ASSERT_EQ(Ioctl(VIDIOC_STREAMON, &type), 0);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(fake_.Poll(&fds, 1, 1000), 1);
  EXPECT_TRUE(fds.revents & POLLIN);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(500));
  fake_.Unplug("/dev/video0");
  v4l2_buffer b = Buffer(0);
  EXPECT_EQ(Ioctl(VIDIOC_DQBUF, &b), -1);
  EXPECT_EQ(errno, ENODEV);
  EXPECT_EQ(fake_.Poll(&fds, 1, 0), 1);
  EXPECT_TRUE(fds.revents & POLLHUP);
  EXPECT_EQ(fake_.Close(fd_), 0);
  EXPECT_EQ(fake_.open_fds(), 0);
}

}  // namespace
}  // namespace footscan
