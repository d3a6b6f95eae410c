// The control half of the USB trigger box: the TriggerSource state machine on top of the
// protocol commands, closing, opening and enumeration. Transport in box_transport.cc.
#include "drivers/usb_trigger/usb_trigger_box.h"

#include "core/logging.h"
#include "drivers/usb_trigger/internal/box_impl.h"

#include <fmt/format.h>

#include <cmath>

namespace footscan {
namespace usb_trigger::internal {

BoxImpl::~BoxImpl() { Close(); }

void BoxImpl::Close() {
  if (handle_ == nullptr) return;
  if (hotplug_) libusb_hotplug_deregister_callback(ctx_->get(), *hotplug_);
  hotplug_.reset();
  std::unique_lock lock(mutex_);
  closing_ = true;
  for (Transfer& t : transfers_) {
    if (t.in_flight) libusb_cancel_transfer(t.transfer);
  }
  // The event thread completes the cancelled transfers; only then may they be freed.
  const bool drained =
      changed_.wait_for(lock, std::chrono::seconds(2), [&] { return in_flight_ == 0; });
  for (Transfer& t : transfers_) {
    if (!t.in_flight && t.transfer != nullptr) libusb_free_transfer(t.transfer);
  }
  if (!drained) {
    FOOTSCAN_LOG_ERROR("drivers", "{}: {} transfers did not finish on close; leaking them", Name(),
                       in_flight_);
  }
  lock.unlock();
  if (interface_claimed_) libusb_release_interface(handle_, kInterfaceNumber);
  libusb_close(handle_);
  handle_ = nullptr;
}

Status BoxImpl::Configure(const TriggerConfiguration& config) {
  if (Status s = CheckUsable("Configure", TriggerState::kIdle); !s.ok()) return s;
  if (!(config.rate_hz > 0.0) || !std::isfinite(config.rate_hz)) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("TriggerConfiguration::rate_hz = {}: must be > 0", config.rate_hz));
  }
  if (!(config.pulse_width_s > 0.0)) {
    return Status(
        StatusCode::kInvalidArgument,
        fmt::format("TriggerConfiguration::pulse_width_s = {}: must be > 0", config.pulse_width_s));
  }
  const double period_ns = std::round(1e9 / config.rate_hz);
  const double width_ns = std::round(config.pulse_width_s * 1e9);
  if (period_ns < box_info_.min_period_ns || period_ns > box_info_.max_period_ns) {
    return Status(
        StatusCode::kOutOfRange,
        fmt::format("{}: rate {} Hz is outside the box's range {:.6g}..{:.6g} Hz", Name(),
                    config.rate_hz, 1e9 / box_info_.max_period_ns, 1e9 / box_info_.min_period_ns));
  }
  if (width_ns < box_info_.min_width_ns || width_ns > period_ns / 2) {
    return Status(
        StatusCode::kOutOfRange,
        fmt::format("{}: pulse width {} s must be in [{} s, half the period {} s]", Name(),
                    config.pulse_width_s, box_info_.min_width_ns * 1e-9, period_ns * 0.5e-9));
  }
  if (config.pulse_count > UINT32_MAX) {
    return Status(StatusCode::kOutOfRange,
                  fmt::format("{}: pulse_count {} exceeds the box's limit {}", Name(),
                              config.pulse_count, UINT32_MAX));
  }
  for (Frame command : {MakeSetRate(0, static_cast<uint32_t>(period_ns)),
                        MakeSetPulseWidth(0, static_cast<uint32_t>(width_ns)),
                        MakeSetPulseCount(0, static_cast<uint32_t>(config.pulse_count))}) {
    if (auto reply = Command(command, MessageType::kAck); !reply) return reply.status();
  }
  config_ = config;
  return Status::Ok();
}

Status BoxImpl::Start() {
  if (Status s = CheckUsable("Start", TriggerState::kIdle); !s.ok()) return s;
  {
    std::lock_guard lock(mutex_);
    pulses_.clear();
    last_pulse_id_.reset();
  }
  if (auto r = Command(MakeCommand(MessageType::kArm, 0), MessageType::kAck); !r) return r.status();
  if (auto r = Command(MakeCommand(MessageType::kStart, 0), MessageType::kAck); !r) {
    (void)Command(MakeCommand(MessageType::kStop, 0), MessageType::kAck);  // back to idle
    return r.status();
  }
  state_ = TriggerState::kRunning;
  return Status::Ok();
}

Status BoxImpl::Stop() {
  if (state_ == TriggerState::kIdle) return Status::Ok();
  if (Status s = CheckUsable("Stop", TriggerState::kRunning); !s.ok()) return s;
  Expected<Frame> reply = Command(MakeCommand(MessageType::kStop, 0), MessageType::kAck);
  // A box that already stopped by itself (pulse_count reached) answers "wrong state".
  if (!reply && reply.status().code() != StatusCode::kFailedPrecondition) return reply.status();
  state_ = TriggerState::kIdle;
  return Status::Ok();
}

Expected<TriggerPulse> BoxImpl::Fire() {
  if (Status s = CheckUsable("Fire", TriggerState::kIdle); !s.ok()) return s;
  // One pulse: a run of pulse count 1, then the configured count again.
  if (auto r = Command(MakeSetPulseCount(0, 1), MessageType::kAck); !r) return r.status();
  Status started = Start();
  Expected<TriggerPulse> pulse =
      started.ok() ? WaitPulse(std::chrono::milliseconds(options_.command_timeout_ms))
                   : Expected<TriggerPulse>(started);
  if (started.ok()) (void)Stop();
  const auto count = static_cast<uint32_t>(config_.pulse_count);
  if (auto r = Command(MakeSetPulseCount(0, count), MessageType::kAck); !r) return r.status();
  return pulse;
}

Expected<TriggerPulse> BoxImpl::WaitPulse(std::chrono::microseconds timeout) {
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, timeout,
                    [&] { return !pulses_.empty() || state_ == TriggerState::kDisconnected; });
  if (!pulses_.empty()) {
    TriggerPulse pulse = pulses_.front();
    pulses_.pop_front();
    return pulse;
  }
  if (state_ == TriggerState::kDisconnected) {
    return Status(StatusCode::kUnavailable, fmt::format("{}: {}", Name(), disconnect_reason_));
  }
  return Status(StatusCode::kTimeout,
                fmt::format("{}: no pulse report within {} ms", Name(), timeout.count() / 1000.0));
}

uint64_t BoxImpl::pulses_fired() const {
  std::lock_guard lock(mutex_);
  return last_pulse_id_ ? *last_pulse_id_ + 1 : 0;
}

Expected<BoxStatus> BoxImpl::QueryStatus() {
  if (state_ == TriggerState::kDisconnected) return CheckUsable("QueryStatus", state_);
  Expected<Frame> reply = Command(MakeCommand(MessageType::kGetStatus, 0), MessageType::kStatus);
  if (!reply) return reply.status();
  return DecodeStatus(*reply);
}

void BoxImpl::SetPulseListener(PulseListener listener) {
  std::lock_guard lock(mutex_);
  listener_ = std::move(listener);
}

UsbTriggerStatistics BoxImpl::Statistics() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace usb_trigger::internal

namespace {

using usb_trigger::UsbContext;
using usb_trigger::internal::BoxImpl;

// Opens every attached box matching the options' ids, calling `accept` with each opened box
// until it returns true (the box is then returned) or the boxes run out.
Expected<std::unique_ptr<UsbTriggerBox>> FindBox(
    const UsbTriggerOptions& options,
    const std::function<bool(std::unique_ptr<UsbTriggerBox>&)>& accept) {
  Expected<std::shared_ptr<UsbContext>> ctx = UsbContext::Create();
  if (!ctx) return ctx.status();
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list((*ctx)->get(), &list);
  if (n < 0) {
    return Status(StatusCode::kIoError,
                  fmt::format("libusb_get_device_list: {}", usb_trigger::LibusbErrorText(int(n))));
  }
  Status last_error(StatusCode::kNotFound,
                    fmt::format("no trigger box (USB {:04x}:{:04x}) is attached", options.vendor_id,
                                options.product_id));
  std::unique_ptr<UsbTriggerBox> found;
  for (ssize_t i = 0; i < n && !found; ++i) {
    libusb_device_descriptor desc{};
    if (libusb_get_device_descriptor(list[i], &desc) != 0) continue;
    if (desc.idVendor != options.vendor_id || desc.idProduct != options.product_id) continue;
    libusb_device_handle* handle = nullptr;
    if (int r = libusb_open(list[i], &handle); r != 0) {
      last_error =
          Status(StatusCode::kUnavailable,
                 fmt::format("cannot open the trigger box on bus {} device {}: {}",
                             libusb_get_bus_number(list[i]), libusb_get_device_address(list[i]),
                             usb_trigger::LibusbErrorText(r)));
      continue;
    }
    auto box = std::make_unique<BoxImpl>(*ctx, handle, options);
    if (Status s = box->Initialize(); !s.ok()) {
      last_error = s;
      continue;
    }
    std::unique_ptr<UsbTriggerBox> candidate = std::move(box);
    if (accept(candidate)) found = std::move(candidate);
  }
  libusb_free_device_list(list, 1);
  if (found) return found;
  return last_error;
}

class UsbTriggerBackend final : public TriggerBackend {
 public:
  explicit UsbTriggerBackend(const UsbTriggerOptions& options) : options_(options) {}
  std::string_view scheme() const override { return "usb-trigger"; }

  Expected<std::vector<TriggerSourceInfo>> Enumerate() override {
    std::vector<TriggerSourceInfo> infos;
    Expected<std::unique_ptr<UsbTriggerBox>> none =
        FindBox(options_, [&](std::unique_ptr<UsbTriggerBox>& box) {
          infos.push_back(box->info());
          return false;
        });
    // No USB at all (a container without /dev/bus/usb) simply means no boxes.
    if (!none && none.status().code() != StatusCode::kNotFound) {
      FOOTSCAN_LOG_WARN("drivers", "usb-trigger: {}", none.status().ToString());
    }
    return infos;
  }

  Expected<std::unique_ptr<TriggerSource>> Open(std::string_view id) override {
    Expected<std::unique_ptr<UsbTriggerBox>> box = OpenUsbTriggerBox(id, options_);
    if (!box) return box.status();
    return std::unique_ptr<TriggerSource>(std::move(*box));
  }

 private:
  UsbTriggerOptions options_;
};

}  // namespace

Status UsbTriggerOptions::Check() const {
  auto fail = [](std::string_view field, auto value, std::string_view expectation) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("UsbTriggerOptions::{} = {}: {}", field, value, expectation));
  };
  if (command_timeout_ms <= 0) return fail("command_timeout_ms", command_timeout_ms, "must be > 0");
  if (pulse_transfers < 1 || pulse_transfers > 32) {
    return fail("pulse_transfers", pulse_transfers, "must be in [1, 32]");
  }
  if (pulse_queue_size < 1) return fail("pulse_queue_size", pulse_queue_size, "must be >= 1");
  return Status::Ok();
}

Expected<std::unique_ptr<UsbTriggerBox>> OpenUsbTriggerBox(std::string_view serial,
                                                           const UsbTriggerOptions& options) {
  if (Status s = options.Check(); !s.ok()) return s;
  Expected<std::unique_ptr<UsbTriggerBox>> box =
      FindBox(options, [&](std::unique_ptr<UsbTriggerBox>& candidate) {
        return serial.empty() || candidate->box_info().serial == serial;
      });
  if (!box && box.status().code() == StatusCode::kNotFound && !serial.empty()) {
    return Status(StatusCode::kNotFound,
                  fmt::format("no trigger box with serial '{}' is attached", serial));
  }
  return box;
}

std::unique_ptr<TriggerBackend> CreateUsbTriggerBackend(const UsbTriggerOptions& options) {
  return std::make_unique<UsbTriggerBackend>(options);
}

}  // namespace footscan
