// The USB trigger box backend ("usb-trigger:<serial>"): a TriggerSource that drives the
// footscan trigger box over libusb-1.0 (protocol in docs/trigger-box.md). One box fires all
// cameras of the rig and reports every pulse with its id and the box time.
//
// Transport: asynchronous transfers only. An event thread runs libusb's event loop; one bulk
// IN transfer waits for replies on kEndpointReplyIn and several interrupt IN transfers for
// pulse reports on kEndpointPulseIn, each resubmitted as it completes. A command is one bulk
// OUT transfer followed by the reply with the same sequence number, or kTimeout after
// UsbTriggerOptions::command_timeout_ms. A malformed reply (bad checksum, short frame,
// unknown message, wrong protocol version) fails the command with a status saying so; a
// malformed pulse report is counted and skipped. Unplugging the box (libusb hotplug where
// supported, else the transfers' NO_DEVICE status) moves it to TriggerState::kDisconnected.
//
// Threading: control calls (Configure/Start/Stop/Fire) from one thread at a time;
// WaitPulse() and the pulse listener may run on other threads. Nothing throws.
#pragma once

#include "drivers/trigger_source.h"
#include "drivers/usb_trigger/protocol.h"

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string_view>

namespace footscan {

struct UsbTriggerOptions {
  int command_timeout_ms = 500;    // reply deadline per command, ms, > 0
  int pulse_transfers = 4;         // interrupt IN transfers kept in flight, 1..32
  size_t pulse_queue_size = 4096;  // pulses WaitPulse() can hold before dropping the oldest, >= 1
  uint16_t vendor_id = usb_trigger::kUsbVendorId;  // USB ids to match
  uint16_t product_id = usb_trigger::kUsbProductId;
  Status Check() const;  // "UsbTriggerOptions::command_timeout_ms = 0: must be > 0"
};

// Counters since the box was opened.
struct UsbTriggerStatistics {
  uint64_t commands_sent = 0;
  uint64_t command_timeouts = 0;
  uint64_t malformed_replies = 0;  // replies that did not decode
  uint64_t stale_replies = 0;      // replies to a command that had already timed out
  uint64_t pulses_received = 0;
  uint64_t malformed_pulse_reports = 0;  // pulse reports that did not decode (skipped)
  uint64_t pulses_dropped = 0;           // queue overflow plus gaps in the pulse ids
};

// The USB trigger box as a TriggerSource, with the box-specific extras.
class UsbTriggerBox : public TriggerSource {
 public:
  using PulseListener = std::function<void(const TriggerPulse& pulse)>;

  // The box's identity and limits, as it reported them when opened.
  virtual const usb_trigger::BoxInfo& box_info() const = 0;
  // Asks the box for its status (GET_STATUS).
  virtual Expected<usb_trigger::BoxStatus> QueryStatus() = 0;
  // Called on the event thread for every pulse report, in order, besides the WaitPulse()
  // queue; keep it short. Replaces any earlier listener; an empty function removes it.
  virtual void SetPulseListener(PulseListener listener) = 0;
  virtual UsbTriggerStatistics Statistics() const = 0;
};

// Opens the box with serial number `serial` ("" = the first box found). kNotFound when no
// such box is attached, kUnavailable when it cannot be opened or claimed (permissions: see
// docs/trigger-box.md for the udev rule), kTimeout when it does not answer GET_INFO.
Expected<std::unique_ptr<UsbTriggerBox>> OpenUsbTriggerBox(std::string_view serial,
                                                           const UsbTriggerOptions& options = {});

// A TriggerBackend for the scheme "usb-trigger": Enumerate() lists every attached box (each is
// opened briefly to read its serial and limits), Open(serial) opens one.
std::unique_ptr<TriggerBackend> CreateUsbTriggerBackend(const UsbTriggerOptions& options = {});

}  // namespace footscan
