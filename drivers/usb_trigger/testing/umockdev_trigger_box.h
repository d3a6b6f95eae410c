// An emulated trigger box for tests: a umockdev testbed holding one USB device with the box's
// descriptors (tests/data/umockdev/trigger-box.umockdev) and a usbdevfs ioctl handler that
// runs TriggerBoxModel behind it. libusb, preloaded with libumockdev-preload (run the test
// under umockdev-wrapper; ReexecUnderUmockdevIfNeeded does that), enumerates the device from
// the testbed's sysfs and talks to it through real usbdevfs ioctls, which umockdev forwards
// to the handler here:
//   USBDEVFS_SUBMITURB     the URB (and its buffer) is resolved and kept; an OUT transfer on
//                          the command endpoint is handed to the model at once
//   USBDEVFS_REAPURB[NDELAY]  returns a finished URB by writing its client address into the
//                          caller's pointer (umockdev_ioctl_data_set_ptr); EAGAIN if none
//   USBDEVFS_DISCARDURB    cancels a pending URB (reaped later with status -ENOENT)
// Header-only because it needs libumockdev, which only the test binaries link.
#pragma once

#include "core/file_util.h"
#include "drivers/usb_trigger/box_model.h"

#include <errno.h>
#include <linux/usbdevice_fs.h>
#include <sys/ioctl.h>
#include <umockdev.h>
#include <unistd.h>

#include <chrono>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

namespace footscan::usb_trigger::testing {

// How the emulated box misbehaves in its replies to commands (not pulse reports).
enum class ReplyFault {
  kNone,
  kBadChecksum,   // one CRC byte flipped
  kShortFrame,    // only the first 5 bytes sent
  kUnknownType,   // message type 0x77, valid CRC
  kWrongVersion,  // protocol version 2, valid CRC
  kSilent,        // the command is accepted on the wire but never answered
};

// Re-executes the current test binary under umockdev-wrapper unless libumockdev-preload is
// already loaded, so a plain `ctest` run works. Returns only when already preloaded.
inline void ReexecUnderUmockdevIfNeeded(int argc, char** argv) {
  const char* preload = std::getenv("LD_PRELOAD");
  if (preload != nullptr && std::strstr(preload, "libumockdev-preload") != nullptr) return;
  // ASan insists on coming first in the library list; umockdev's preload comes first here.
  const char* asan = std::getenv("ASAN_OPTIONS");
  const std::string asan_options =
      (asan != nullptr && *asan != '\0' ? std::string(asan) + ":" : "") +
      "verify_asan_link_order=0";
  setenv("ASAN_OPTIONS", asan_options.c_str(), 1);
  std::vector<char*> args;
  std::string wrapper = "umockdev-wrapper";
  args.push_back(wrapper.data());
  char self[4096] = {};
  if (readlink("/proc/self/exe", self, sizeof(self) - 1) <= 0) {
    std::perror("readlink /proc/self/exe");
    std::_Exit(127);
  }
  args.push_back(self);
  for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  execvp("umockdev-wrapper", args.data());
  std::perror("exec umockdev-wrapper (install the umockdev package)");
  std::_Exit(127);
}

class EmulatedTriggerBox {
 public:
  static constexpr const char* kDevNode = "/dev/bus/usb/001/007";

  explicit EmulatedTriggerBox(BoxInfo info = DefaultInfo())
      : model_(std::move(info)), epoch_(std::chrono::steady_clock::now()) {
    testbed_ = umockdev_testbed_new();
    const std::string path =
        std::string(FOOTSCAN_SOURCE_DIR) + "/tests/data/umockdev/trigger-box.umockdev";
    GError* error = nullptr;
    if (!umockdev_testbed_add_from_file(testbed_, path.c_str(), &error)) {
      std::fprintf(stderr, "umockdev: %s: %s\n", path.c_str(), error->message);
      std::abort();
    }
    handler_ = umockdev_ioctl_base_new();
    g_signal_connect(handler_, "handle-ioctl", G_CALLBACK(&EmulatedTriggerBox::OnIoctl), this);
    if (!umockdev_testbed_attach_ioctl(testbed_, kDevNode, handler_, &error)) {
      std::fprintf(stderr, "umockdev attach_ioctl: %s\n", error->message);
      std::abort();
    }
  }

  ~EmulatedTriggerBox() {
    umockdev_testbed_detach_ioctl(testbed_, kDevNode, nullptr);
    g_object_unref(handler_);
    g_object_unref(testbed_);
  }
  EmulatedTriggerBox(const EmulatedTriggerBox&) = delete;
  EmulatedTriggerBox& operator=(const EmulatedTriggerBox&) = delete;

  static BoxInfo DefaultInfo() {
    return BoxInfo{0x0102, 1'000'000, 1'000'000'000, 10'000, 12, "FSTB-EMU-0001"};
  }

  void SetReplyFault(ReplyFault fault) {
    std::lock_guard lock(mutex_);
    fault_ = fault;
  }
  // Commands the box received (decoded or not), for assertions.
  size_t commands_received() const {
    std::lock_guard lock(mutex_);
    return commands_received_;
  }
  // Unplugs the box: the testbed device disappears (a udev "remove" event); as usbdevfs does
  // after a disconnect, pending URBs complete with -ESHUTDOWN and every later call fails
  // with ENODEV.
  void Unplug() {
    {
      std::lock_guard lock(mutex_);
      unplugged_ = true;
      // usbdevfs kills every pending URB with -ESHUTDOWN; they stay reapable.
      for (std::deque<PendingUrb>* queue : {&reply_urbs_, &pulse_urbs_}) {
        for (PendingUrb& urb : *queue) {
          SetResult(urb, -ESHUTDOWN, 0);
          done_.push_back(urb);
        }
        queue->clear();
      }
    }
    const std::string syspath = "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-4";
    umockdev_testbed_uevent(testbed_, syspath.c_str(), "remove");
    umockdev_testbed_remove_device(testbed_, syspath.c_str());
  }
  uint64_t NowNs() const {
    return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                     std::chrono::steady_clock::now() - epoch_)
                                     .count());
  }

 private:
  struct PendingUrb {
    UMockdevIoctlData* urb = nullptr;     // resolved struct usbdevfs_urb (owned ref)
    UMockdevIoctlData* buffer = nullptr;  // resolved transfer buffer (owned ref; may be null)
    uint8_t endpoint = 0;
    int buffer_length = 0;
  };

  static gboolean OnIoctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    static_cast<EmulatedTriggerBox*>(self)->Handle(client);
    return TRUE;
  }

  void Handle(UMockdevIoctlClient* client) {
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    std::lock_guard lock(mutex_);
    const bool reap = request == USBDEVFS_REAPURB || request == USBDEVFS_REAPURBNDELAY;
    if (unplugged_ && !(reap && !done_.empty())) {
      return umockdev_ioctl_client_complete(client, -1, ENODEV);
    }
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* caps = umockdev_ioctl_data_resolve(arg, 0, sizeof(uint32_t), nullptr);
        uint32_t value = USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                         USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        if (caps != nullptr) umockdev_ioctl_data_update(caps, 0, (guint8*)&value, sizeof(value));
        return umockdev_ioctl_client_complete(client, 0, 0);
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_CLEAR_HALT:
      case USBDEVFS_RESET:
      case USBDEVFS_SETINTERFACE:
      case USBDEVFS_SETCONFIGURATION:
        return umockdev_ioctl_client_complete(client, 0, 0);
      case USBDEVFS_SUBMITURB:
        return Submit(client, arg);
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY:
        return Reap(client, arg);
      case USBDEVFS_DISCARDURB:
        return Discard(client, arg);
      case USBDEVFS_GETDRIVER:
        return umockdev_ioctl_client_complete(client, -1, ENODATA);
      default:
        return umockdev_ioctl_client_complete(client, -1, ENOTTY);
    }
  }

  void Submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    UMockdevIoctlData* urb_data =
        umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
    if (urb_data == nullptr) return umockdev_ioctl_client_complete(client, -1, EFAULT);
    auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
    PendingUrb pending;
    pending.endpoint = urb->endpoint;
    pending.buffer_length = urb->buffer_length;
    pending.urb = static_cast<UMockdevIoctlData*>(g_object_ref(urb_data));
    if (urb->buffer_length > 0) {
      UMockdevIoctlData* buffer = umockdev_ioctl_data_resolve(
          urb_data, offsetof(usbdevfs_urb, buffer), urb->buffer_length, nullptr);
      if (buffer != nullptr) pending.buffer = static_cast<UMockdevIoctlData*>(g_object_ref(buffer));
    }
    if (pending.endpoint == kEndpointCommandOut) {
      ++commands_received_;
      std::span<const uint8_t> bytes;
      if (pending.buffer != nullptr) {
        bytes = {pending.buffer->data, static_cast<size_t>(pending.buffer_length)};
      }
      std::vector<uint8_t> reply = model_.HandleCommand(bytes, NowNs());
      if (ApplyFault(reply)) replies_.push_back(std::move(reply));
      SetResult(pending, 0, pending.buffer_length);
      done_.push_back(pending);
    } else if (pending.endpoint == kEndpointReplyIn) {
      reply_urbs_.push_back(pending);
    } else if (pending.endpoint == kEndpointPulseIn) {
      pulse_urbs_.push_back(pending);
    } else {
      SetResult(pending, -EPIPE, 0);  // endpoint 0 and others: stall
      done_.push_back(pending);
    }
    umockdev_ioctl_client_complete(client, 0, 0);
  }

  // Returns false when the reply is to be dropped (kSilent).
  bool ApplyFault(std::vector<uint8_t>& reply) {
    auto recrc = [&] {
      reply.resize(reply.size() - kCrcSize);
      const uint16_t crc = Crc16Ccitt(reply);
      reply.push_back(crc & 0xFF);
      reply.push_back(crc >> 8);
    };
    switch (fault_) {
      case ReplyFault::kNone:
        return true;
      case ReplyFault::kBadChecksum:
        reply.back() ^= 0x5A;
        return true;
      case ReplyFault::kShortFrame:
        reply.resize(5);
        return true;
      case ReplyFault::kUnknownType:
        reply[3] = 0x77;
        recrc();
        return true;
      case ReplyFault::kWrongVersion:
        reply[2] = 2;
        recrc();
        return true;
      case ReplyFault::kSilent:
        return false;
    }
    return true;
  }

  // Moves the IN URBs that can finish now (a reply waiting, a pulse due) to done_.
  void Progress() {
    while (!replies_.empty() && !reply_urbs_.empty()) {
      Fill(reply_urbs_.front(), replies_.front());
      done_.push_back(reply_urbs_.front());
      reply_urbs_.pop_front();
      replies_.pop_front();
    }
    if (pulse_urbs_.empty()) return;
    for (const PulseReport& report : model_.TakePulseReports(NowNs(), pulse_urbs_.size())) {
      Fill(pulse_urbs_.front(), *EncodeFrame(MakePulseReport(report)));
      done_.push_back(pulse_urbs_.front());
      pulse_urbs_.pop_front();
    }
  }

  void Fill(PendingUrb& urb, const std::vector<uint8_t>& bytes) {
    const int n = std::min<int>(urb.buffer_length, static_cast<int>(bytes.size()));
    if (urb.buffer != nullptr && n > 0) {
      umockdev_ioctl_data_update(urb.buffer, 0, const_cast<guint8*>(bytes.data()), n);
    }
    SetResult(urb, 0, n);
  }

  static void SetResult(PendingUrb& urb, int status, int actual_length) {
    umockdev_ioctl_data_update(urb.urb, offsetof(usbdevfs_urb, status),
                               reinterpret_cast<guint8*>(&status), sizeof(status));
    umockdev_ioctl_data_update(urb.urb, offsetof(usbdevfs_urb, actual_length),
                               reinterpret_cast<guint8*>(&actual_length), sizeof(actual_length));
  }

  void Reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    Progress();
    if (done_.empty()) return umockdev_ioctl_client_complete(client, -1, EAGAIN);
    UMockdevIoctlData* target = umockdev_ioctl_data_resolve(arg, 0, sizeof(void*), nullptr);
    if (target == nullptr) return umockdev_ioctl_client_complete(client, -1, EFAULT);
    PendingUrb urb = done_.front();
    done_.pop_front();
    umockdev_ioctl_data_set_ptr(target, 0, urb.urb);
    umockdev_ioctl_client_complete(client, 0, 0);
    if (urb.buffer != nullptr) g_object_unref(urb.buffer);
    g_object_unref(urb.urb);
  }

  void Discard(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    const gulong address = *reinterpret_cast<const gulong*>(arg->data);
    for (std::deque<PendingUrb>* queue : {&reply_urbs_, &pulse_urbs_}) {
      for (auto it = queue->begin(); it != queue->end(); ++it) {
        if (it->urb->client_addr != address) continue;
        SetResult(*it, -ENOENT, 0);
        done_.push_back(*it);
        queue->erase(it);
        return umockdev_ioctl_client_complete(client, 0, 0);
      }
    }
    umockdev_ioctl_client_complete(client, -1, EINVAL);
  }

  mutable std::mutex mutex_;
  TriggerBoxModel model_;
  std::chrono::steady_clock::time_point epoch_;
  UMockdevTestbed* testbed_ = nullptr;
  UMockdevIoctlBase* handler_ = nullptr;
  ReplyFault fault_ = ReplyFault::kNone;
  bool unplugged_ = false;
  size_t commands_received_ = 0;
  std::deque<std::vector<uint8_t>> replies_;
  std::deque<PendingUrb> reply_urbs_;
  std::deque<PendingUrb> pulse_urbs_;
  std::deque<PendingUrb> done_;
};

}  // namespace footscan::usb_trigger::testing
