#include "drivers/usb_trigger/usb_context.h"

#include "core/logging.h"

#include <fmt/format.h>

namespace footscan::usb_trigger {

Expected<std::shared_ptr<UsbContext>> UsbContext::Create() {
  libusb_context* ctx = nullptr;
  const int r = libusb_init(&ctx);
  if (r != 0) {
    return Status(
        StatusCode::kUnavailable,
        fmt::format("libusb_init failed: {}; is /dev/bus/usb available?", LibusbErrorText(r)));
  }
  return std::shared_ptr<UsbContext>(new UsbContext(ctx));
}

UsbContext::UsbContext(libusb_context* ctx) : ctx_(ctx) {
  thread_ = std::thread([this] { EventLoop(); });
}

UsbContext::~UsbContext() {
  stop_ = true;
  libusb_interrupt_event_handler(ctx_);
  thread_.join();
  libusb_exit(ctx_);
}

void UsbContext::EventLoop() {
  while (!stop_) {
    timeval timeout{0, 50'000};
    const int r = libusb_handle_events_timeout_completed(ctx_, &timeout, nullptr);
    if (r != 0 && r != LIBUSB_ERROR_INTERRUPTED) {
      FOOTSCAN_LOG_WARN("drivers", "libusb event loop: {}", LibusbErrorText(r));
    }
  }
}

std::string LibusbErrorText(int error) {
  return fmt::format("{} ({})", libusb_error_name(error), libusb_strerror(error));
}

}  // namespace footscan::usb_trigger
