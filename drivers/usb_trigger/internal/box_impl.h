// BoxImpl: the UsbTriggerBox implementation, shared by the transport half
// (box_transport.cc: transfers, command/reply matching, pulse reports, disconnects) and the
// control half (usb_trigger_box.cc: the TriggerSource state machine, opening, enumeration).
#pragma once

#include "drivers/usb_trigger/protocol.h"
#include "drivers/usb_trigger/usb_context.h"
#include "drivers/usb_trigger/usb_trigger_box.h"

#include <libusb.h>

#include <array>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace footscan::usb_trigger::internal {

class BoxImpl final : public UsbTriggerBox {
 public:
  BoxImpl(std::shared_ptr<UsbContext> ctx, libusb_device_handle* handle,
          const UsbTriggerOptions& options)
      : ctx_(std::move(ctx)), handle_(handle), options_(options) {}
  ~BoxImpl() override;

  // Claims the interface, starts the IN transfers and reads the box's info.
  Status Initialize();

  const TriggerSourceInfo& info() const override { return info_; }
  TriggerState state() const override { return state_.load(); }
  Status Configure(const TriggerConfiguration& config) override;
  Status Start() override;
  Status Stop() override;
  Expected<TriggerPulse> Fire() override;
  Expected<TriggerPulse> WaitPulse(std::chrono::microseconds timeout) override;
  uint64_t pulses_fired() const override;

  const BoxInfo& box_info() const override { return box_info_; }
  Expected<BoxStatus> QueryStatus() override;
  void SetPulseListener(PulseListener listener) override;
  UsbTriggerStatistics Statistics() const override;

 private:
  enum class Kind { kCommandOut, kReplyIn, kPulseIn };
  struct Transfer {
    BoxImpl* owner = nullptr;
    Kind kind = Kind::kReplyIn;
    libusb_transfer* transfer = nullptr;
    std::array<uint8_t, kMaxFrameSize> buffer{};
    bool in_flight = false;
  };

  static void LIBUSB_CALL OnTransferDone(libusb_transfer* transfer);
  static int LIBUSB_CALL OnHotplug(libusb_context*, libusb_device* device,
                                   libusb_hotplug_event event, void* user_data);
  void OnDone(Transfer& t);
  Status SubmitLocked(Transfer& t);
  void HandleReply(std::span<const uint8_t> bytes);
  void HandlePulse(std::span<const uint8_t> bytes);
  void DisconnectLocked(const std::string& reason);
  Expected<Frame> Transact(Frame command);
  // Sends `command`, expects a reply of `expected` type (ACK of the same type for commands).
  Expected<Frame> Command(Frame command, MessageType expected);
  Status CheckUsable(std::string_view call, TriggerState required) const;
  std::string Name() const { return info_.uri.empty() ? "usb-trigger" : info_.uri; }
  void Close();

  std::shared_ptr<UsbContext> ctx_;
  libusb_device_handle* handle_;
  UsbTriggerOptions options_;
  TriggerSourceInfo info_;
  BoxInfo box_info_;
  TriggerConfiguration config_;
  std::atomic<TriggerState> state_{TriggerState::kIdle};
  std::optional<libusb_hotplug_callback_handle> hotplug_;
  bool interface_claimed_ = false;

  std::mutex command_mutex_;  // one command at a time
  uint16_t next_sequence_ = 1;

  mutable std::mutex mutex_;  // guards everything below
  std::condition_variable changed_;
  std::deque<Transfer> transfers_;  // stable addresses: libusb keeps pointers to them
  int in_flight_ = 0;
  bool closing_ = false;
  bool command_out_done_ = true;
  std::optional<uint16_t> awaited_sequence_;
  std::optional<Expected<Frame>> reply_;
  std::string disconnect_reason_;
  std::deque<TriggerPulse> pulses_;
  std::optional<pulse_id_t> last_pulse_id_;
  PulseListener listener_;
  UsbTriggerStatistics stats_;
};

}  // namespace footscan::usb_trigger::internal
