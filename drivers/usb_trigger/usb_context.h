// UsbContext: a libusb context with the event thread that runs its event loop, so
// asynchronous transfer and hotplug callbacks fire without a caller polling. Shared by the
// boxes opened from it; the last owner stops the thread and exits libusb.
#pragma once

#include "core/status.h"

#include <libusb.h>

#include <atomic>
#include <memory>
#include <string>
#include <thread>

namespace footscan::usb_trigger {

class UsbContext {
 public:
  static Expected<std::shared_ptr<UsbContext>> Create();
  ~UsbContext();
  UsbContext(const UsbContext&) = delete;
  UsbContext& operator=(const UsbContext&) = delete;

  libusb_context* get() const { return ctx_; }

 private:
  explicit UsbContext(libusb_context* ctx);
  void EventLoop();

  libusb_context* ctx_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// "LIBUSB_ERROR_BUSY (Resource busy)"
std::string LibusbErrorText(int error);

}  // namespace footscan::usb_trigger
