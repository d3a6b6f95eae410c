#include "core/logging.h"
#include "drivers/usb_trigger/internal/box_impl.h"

#include <fmt/format.h>

namespace footscan::usb_trigger::internal {
namespace {

using Clock = std::chrono::steady_clock;

int64_t HostNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

}  // namespace

Status BoxImpl::Initialize() {
  int r = libusb_claim_interface(handle_, kInterfaceNumber);
  if (r != 0) {
    return Status(StatusCode::kUnavailable,
                  fmt::format("trigger box: cannot claim USB interface {}: {}; another program "
                              "may hold the box, or the udev rule in docs/trigger-box.md is "
                              "missing",
                              kInterfaceNumber, LibusbErrorText(r)));
  }
  interface_claimed_ = true;
  {
    std::lock_guard lock(mutex_);
    transfers_.push_back({this, Kind::kCommandOut});
    transfers_.push_back({this, Kind::kReplyIn});
    for (int i = 0; i < options_.pulse_transfers; ++i) transfers_.push_back({this, Kind::kPulseIn});
    for (Transfer& t : transfers_) {
      t.transfer = libusb_alloc_transfer(0);
      if (t.transfer == nullptr)
        return Status(StatusCode::kResourceExhausted, "libusb_alloc_transfer");
      if (t.kind == Kind::kCommandOut) continue;
      if (Status s = SubmitLocked(t); !s.ok()) return s;
    }
  }
  Expected<Frame> reply = Command(MakeCommand(MessageType::kGetInfo, 0), MessageType::kInfo);
  if (!reply) return reply.status();
  Expected<BoxInfo> info = DecodeInfo(*reply);
  if (!info) return info.status();
  box_info_ = *info;
  std::unique_lock info_lock(mutex_);  // the event thread reads info_ (Name()) in its logs
  info_.uri = "usb-trigger:" + box_info_.serial;
  info_.backend = "usb-trigger";
  info_.vendor = "footscan";
  info_.model = fmt::format("trigger box (firmware {}.{})", box_info_.firmware_version >> 8,
                            box_info_.firmware_version & 0xFF);
  info_.serial = box_info_.serial;
  for (int i = 0; i < box_info_.num_outputs; ++i) info_.outputs.push_back(fmt::format("out{}", i));
  info_.max_rate_hz = box_info_.min_period_ns > 0 ? 1e9 / box_info_.min_period_ns : 0.0;
  info_lock.unlock();
  if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
    libusb_hotplug_callback_handle handle = 0;
    r = libusb_hotplug_register_callback(
        ctx_->get(), LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT, LIBUSB_HOTPLUG_NO_FLAGS, options_.vendor_id,
        options_.product_id, LIBUSB_HOTPLUG_MATCH_ANY, &BoxImpl::OnHotplug, this, &handle);
    if (r == 0) hotplug_ = handle;
  }
  FOOTSCAN_LOG_INFO("drivers", "opened {} ({}, {} outputs)", info_.uri, info_.model,
                    box_info_.num_outputs);
  return Status::Ok();
}

Status BoxImpl::SubmitLocked(Transfer& t) {
  const bool out = t.kind == Kind::kCommandOut;
  const unsigned char endpoint = t.kind == Kind::kCommandOut ? kEndpointCommandOut
                                 : t.kind == Kind::kReplyIn  ? kEndpointReplyIn
                                                             : kEndpointPulseIn;
  const int length = out ? t.transfer->length : static_cast<int>(t.buffer.size());
  const unsigned timeout = out ? static_cast<unsigned>(options_.command_timeout_ms) : 0;
  if (t.kind == Kind::kPulseIn) {
    libusb_fill_interrupt_transfer(t.transfer, handle_, endpoint, t.buffer.data(), length,
                                   &BoxImpl::OnTransferDone, &t, timeout);
  } else {
    libusb_fill_bulk_transfer(t.transfer, handle_, endpoint, t.buffer.data(), length,
                              &BoxImpl::OnTransferDone, &t, timeout);
  }
  const int r = libusb_submit_transfer(t.transfer);
  if (r != 0) {
    if (r == LIBUSB_ERROR_NO_DEVICE) DisconnectLocked("the box was unplugged");
    return Status(r == LIBUSB_ERROR_NO_DEVICE ? StatusCode::kUnavailable : StatusCode::kIoError,
                  fmt::format("{}: submitting a transfer on endpoint 0x{:02X} failed: {}", Name(),
                              endpoint, LibusbErrorText(r)));
  }
  t.in_flight = true;
  ++in_flight_;
  return Status::Ok();
}

void LIBUSB_CALL BoxImpl::OnTransferDone(libusb_transfer* transfer) {
  auto* t = static_cast<Transfer*>(transfer->user_data);
  t->owner->OnDone(*t);
}

int LIBUSB_CALL BoxImpl::OnHotplug(libusb_context*, libusb_device* device, libusb_hotplug_event,
                                   void* user_data) {
  auto* self = static_cast<BoxImpl*>(user_data);
  if (device == libusb_get_device(self->handle_)) {
    std::lock_guard lock(self->mutex_);
    self->DisconnectLocked("the box was unplugged (hotplug event)");
  }
  return 0;
}

void BoxImpl::OnDone(Transfer& t) {
  const libusb_transfer_status status = t.transfer->status;
  const std::span<const uint8_t> bytes(t.buffer.data(),
                                       static_cast<size_t>(t.transfer->actual_length));
  if (status == LIBUSB_TRANSFER_COMPLETED && t.kind == Kind::kPulseIn) HandlePulse(bytes);
  std::unique_lock lock(mutex_);
  t.in_flight = false;
  --in_flight_;
  if (status == LIBUSB_TRANSFER_COMPLETED && t.kind == Kind::kReplyIn) HandleReply(bytes);
  if (t.kind == Kind::kCommandOut) command_out_done_ = true;
  if (status == LIBUSB_TRANSFER_NO_DEVICE) DisconnectLocked("the box was unplugged");
  if (status != LIBUSB_TRANSFER_COMPLETED && status != LIBUSB_TRANSFER_CANCELLED &&
      status != LIBUSB_TRANSFER_NO_DEVICE) {
    FOOTSCAN_LOG_WARN("drivers", "{}: transfer finished with status {}", Name(),
                      libusb_error_name(status));
  }
  const bool resubmit = t.kind != Kind::kCommandOut && !closing_ &&
                        state_ != TriggerState::kDisconnected &&
                        status != LIBUSB_TRANSFER_CANCELLED;
  if (resubmit) (void)SubmitLocked(t);
  changed_.notify_all();
}

void BoxImpl::HandleReply(std::span<const uint8_t> bytes) {
  Expected<Frame> frame = DecodeFrame(bytes);
  if (!frame) {
    ++stats_.malformed_replies;
    FOOTSCAN_LOG_WARN("drivers", "{}: malformed reply: {}", Name(), frame.status().message());
    if (awaited_sequence_) reply_ = frame.status();
    return;
  }
  if (!awaited_sequence_ || frame->sequence != *awaited_sequence_) {
    ++stats_.stale_replies;
    return;
  }
  reply_ = std::move(*frame);
}

void BoxImpl::HandlePulse(std::span<const uint8_t> bytes) {
  Expected<Frame> frame = DecodeFrame(bytes);
  Expected<PulseReport> report =
      frame ? DecodePulseReport(*frame) : Expected<PulseReport>(frame.status());
  PulseListener listener;
  TriggerPulse pulse;
  {
    std::lock_guard lock(mutex_);
    if (!report) {
      ++stats_.malformed_pulse_reports;
      FOOTSCAN_LOG_WARN("drivers", "{}: skipped a malformed pulse report: {}", Name(),
                        report.status().message());
      return;
    }
    pulse.pulse_id = report->pulse_id;
    pulse.device_time_ns = static_cast<int64_t>(report->device_time_ns);
    pulse.clock = TimestampClock::kDeviceCounter;
    pulse.host_time_ns = HostNowNs();
    if (last_pulse_id_ && pulse.pulse_id > *last_pulse_id_ + 1) {
      stats_.pulses_dropped += pulse.pulse_id - *last_pulse_id_ - 1;  // lost on the box
    }
    last_pulse_id_ = pulse.pulse_id;
    ++stats_.pulses_received;
    if (pulses_.size() >= options_.pulse_queue_size) {
      pulses_.pop_front();
      ++stats_.pulses_dropped;
    }
    pulses_.push_back(pulse);
    listener = listener_;
  }
  changed_.notify_all();
  if (listener) listener(pulse);
}

void BoxImpl::DisconnectLocked(const std::string& reason) {
  if (state_ == TriggerState::kDisconnected) return;
  state_ = TriggerState::kDisconnected;
  disconnect_reason_ = reason;
  FOOTSCAN_LOG_WARN("drivers", "{}: disconnected: {}", Name(), reason);
  changed_.notify_all();
}

Expected<Frame> BoxImpl::Transact(Frame command) {
  std::lock_guard command_lock(command_mutex_);
  if (next_sequence_ == 0) next_sequence_ = 1;  // 0 is the pulse reports' sequence
  command.sequence = next_sequence_++;
  Expected<std::vector<uint8_t>> bytes = EncodeFrame(command);
  if (!bytes) return bytes.status();
  const std::string what = MessageTypeName(static_cast<uint8_t>(command.type));
  std::unique_lock lock(mutex_);
  if (state_ == TriggerState::kDisconnected) {
    return Status(StatusCode::kUnavailable, fmt::format("{}: {}", Name(), disconnect_reason_));
  }
  Transfer& out = transfers_.front();
  std::copy(bytes->begin(), bytes->end(), out.buffer.begin());
  out.transfer->length = static_cast<int>(bytes->size());
  awaited_sequence_ = command.sequence;
  reply_.reset();
  command_out_done_ = false;
  if (Status s = SubmitLocked(out); !s.ok()) {
    command_out_done_ = true;
    awaited_sequence_.reset();
    return s;
  }
  ++stats_.commands_sent;
  const auto deadline = Clock::now() + std::chrono::milliseconds(options_.command_timeout_ms);
  changed_.wait_until(lock, deadline, [&] {
    return (reply_.has_value() && command_out_done_) || state_ == TriggerState::kDisconnected;
  });
  awaited_sequence_.reset();
  if (!command_out_done_) {
    // The OUT transfer must finish before its buffer is reused: cancel and wait for it.
    libusb_cancel_transfer(out.transfer);
    changed_.wait_for(lock, std::chrono::seconds(2), [&] { return command_out_done_; });
  }
  if (reply_.has_value()) {
    Expected<Frame> reply = std::move(*reply_);
    reply_.reset();
    if (!reply) return reply.status().WithContext(fmt::format("{}: reply to {}", Name(), what));
    return reply;
  }
  if (state_ == TriggerState::kDisconnected) {
    return Status(StatusCode::kUnavailable, fmt::format("{}: {}", Name(), disconnect_reason_));
  }
  ++stats_.command_timeouts;
  return Status(StatusCode::kTimeout,
                fmt::format("{}: no reply to {} within {} ms; check the USB cable and that the "
                            "box is powered",
                            Name(), what, options_.command_timeout_ms));
}

Expected<Frame> BoxImpl::Command(Frame command, MessageType expected) {
  const std::string what = MessageTypeName(static_cast<uint8_t>(command.type));
  const MessageType sent_type = command.type;
  Expected<Frame> reply = Transact(std::move(command));
  if (!reply) return reply;
  if (reply->type == MessageType::kNak) {
    Expected<Nak> nak = DecodeNak(*reply);
    if (!nak) return nak.status();
    const auto code = static_cast<NakCode>(nak->code);
    const StatusCode status = code == NakCode::kWrongState   ? StatusCode::kFailedPrecondition
                              : code == NakCode::kOutOfRange ? StatusCode::kOutOfRange
                                                             : StatusCode::kInvalidArgument;
    return Status(status,
                  fmt::format("{}: the box refused {}: {}", Name(), what, NakCodeName(nak->code)));
  }
  const bool ack_ok =
      expected != MessageType::kAck ||
      (reply->type == MessageType::kAck && DecodeAck(*reply) && *DecodeAck(*reply) == sent_type);
  if (reply->type != expected || !ack_ok) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: the box answered {} with {}, expected {}", Name(), what,
                              MessageTypeName(static_cast<uint8_t>(reply->type)),
                              MessageTypeName(static_cast<uint8_t>(expected))));
  }
  return reply;
}

Status BoxImpl::CheckUsable(std::string_view call, TriggerState required) const {
  const TriggerState now = state_;
  if (now == TriggerState::kDisconnected) {
    std::lock_guard lock(mutex_);
    return Status(StatusCode::kUnavailable,
                  fmt::format("{}: {}: {}", Name(), call, disconnect_reason_));
  }
  if (now != required) {
    return Status(
        StatusCode::kFailedPrecondition,
        fmt::format("{}: {} needs the source {}", Name(), call,
                    required == TriggerState::kIdle ? "idle (call Stop() first)" : "running"));
  }
  return Status::Ok();
}

}  // namespace footscan::usb_trigger::internal
