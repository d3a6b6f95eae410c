#include "sim/sim_serve.h"

#include <arpa/inet.h>
#include <arv.h>
#include <fmt/format.h>

#include <cstring>
#include <mutex>

#include "core/error.h"
#include "core/logging.h"
#include "sim/sim_record_scene.h"

namespace footscan {

namespace {

// The IPv4 address `offset` after `first` (dotted quad); InvalidArgument if it is not one.
std::string AddressAfter(const std::string& first, size_t offset) {
  in_addr address{};
  if (inet_pton(AF_INET, first.c_str(), &address) != 1) {
    throw InvalidArgument(fmt::format("SimServeOptions::first_address = \"{}\": expected an "
                                      "IPv4 address", first));
  }
  address.s_addr = htonl(ntohl(address.s_addr) + static_cast<uint32_t>(offset));
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &address, text, sizeof(text));
  return text;
}

}  // namespace

// One served camera: its rendered frames (one per frameset) and how many it emitted.
struct ServedContext {
  std::vector<const Image*> frames;
  bool loop = true;
  ArvFakeCamera* fake = nullptr;
  std::atomic<uint64_t> served{0};
};

struct SimServer::Impl {
  std::unique_ptr<SimSceneRenderer> renderer;
  std::vector<std::unique_ptr<ServedContext>> contexts;
  std::vector<ArvGvFakeCamera*> fakes;

  ~Impl() {
    for (ArvGvFakeCamera* fake : fakes) g_object_unref(fake);
  }
};

namespace {

uint32_t ReadRegister(ArvFakeCamera* fake, uint32_t address) {
  guint32 value = 0;
  arv_fake_camera_read_register(fake, address, &value);
  return value;
}

// The fill-pattern callback (the fake camera's thread, under its fill mutex): frame n of this
// camera is its image of frameset n, the ROI window of it; black past the end without looping.
void FillFromRender(ArvBuffer* buffer, void* data, guint32 /*exposure_us*/, guint32 /*gain*/,
                    ArvPixelFormat pixel_format) {
  auto* context = static_cast<ServedContext*>(data);
  // The size arv_buffer_get_data reports is the last received size (0 for a camera's own
  // buffer); the fake camera only calls us for a buffer of at least the ROI's payload.
  auto* out = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, nullptr)));
  const int width = static_cast<int>(ReadRegister(context->fake, ARV_FAKE_CAMERA_REGISTER_WIDTH));
  const int height = static_cast<int>(ReadRegister(context->fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT));
  const int x0 = static_cast<int>(ReadRegister(context->fake, ARV_FAKE_CAMERA_REGISTER_X_OFFSET));
  const int y0 = static_cast<int>(ReadRegister(context->fake, ARV_FAKE_CAMERA_REGISTER_Y_OFFSET));
  const size_t bytes_per_pixel = pixel_format == ARV_PIXEL_FORMAT_MONO_16 ? 2 : 1;
  if (out == nullptr) return;
  std::memset(out, 0, static_cast<size_t>(width) * height * bytes_per_pixel);
  const uint64_t n = context->served.fetch_add(1);
  const size_t count = context->frames.size();
  if (count == 0 || (!context->loop && n >= count)) return;
  const Image& image = *context->frames[static_cast<size_t>(n % count)];
  for (int y = 0; y < height && y + y0 < image.height(); ++y) {
    const uint8_t* row = image.Row(y + y0);
    uint8_t* dst = out + static_cast<size_t>(y) * width * bytes_per_pixel;
    for (int x = 0; x < width && x + x0 < image.width(); ++x) {
      if (bytes_per_pixel == 1) {
        dst[x] = row[x + x0];
      } else {
        const uint16_t value = static_cast<uint16_t>(row[x + x0] << 8);
        std::memcpy(dst + 2 * x, &value, 2);
      }
    }
  }
}

}  // namespace

SimServer::SimServer(const SimScene& scene, const SimServeOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->renderer = std::make_unique<SimSceneRenderer>(scene);
  const SimSceneRenderer& renderer = *impl_->renderer;
  {
    ProgressReporter progress("sim serve: rendering",
                              static_cast<size_t>(renderer.num_framesets()), options.progress);
    for (int k = 0; k < renderer.num_framesets(); ++k) {
      framesets_.push_back(renderer.Render(k));
      progress.Advance();
    }
  }
  const Rig& rig = renderer.rig();
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const RigCamera& camera = rig.cameras[i];
    ServedCamera served;
    served.camera_id = camera.id;
    served.name = camera.name;
    served.address = AddressAfter(options.first_address, i);
    served.serial = fmt::format("{}{}", options.serial_prefix, camera.id);
    served.uri = "aravis:" + served.address;
    served.width = camera.width;
    served.height = camera.height;

    auto context = std::make_unique<ServedContext>();
    context->loop = options.loop;
    for (const FramesetRender& frameset : framesets_) context->frames.push_back(&frameset.cameras[i].image);
    ArvGvFakeCamera* gv = arv_gv_fake_camera_new_full(served.address.c_str(), served.serial.c_str(),
                                                      nullptr);
    if (gv == nullptr || !arv_gv_fake_camera_is_running(gv)) {
      if (gv != nullptr) g_object_unref(gv);
      throw IoError(fmt::format(
          "sim serve: no GigE Vision fake camera for {} on {}: the address must be on this host "
          "(tools/ci/setup-loopback.sh adds 127.0.0.2-9 on lo) and UDP port 3956 on it free",
          camera.name, served.address));
    }
    impl_->fakes.push_back(gv);
    ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(gv);
    context->fake = fake;
    // The rig camera's sensor, full frame by default.
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_WIDTH, camera.width);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_HEIGHT, camera.height);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, camera.width);
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, camera.height);
    arv_fake_camera_set_fill_pattern(fake, &FillFromRender, context.get());
    impl_->contexts.push_back(std::move(context));
    cameras_.push_back(served);
    FOOTSCAN_LOG_INFO("sim", "serving {} (id {}) as GigE Vision camera {} on {}", camera.name,
                      camera.id, served.serial, served.address);
  }
}

SimServer::~SimServer() = default;

const Rig& SimServer::rig() const { return impl_->renderer->rig(); }

uint64_t SimServer::frames_served(size_t camera) const {
  return impl_->contexts.at(camera)->served.load();
}

nlohmann::json SimServer::CaptureConfigJson(const std::string& output, double frame_rate_hz,
                                            uint64_t frame_count) const {
  nlohmann::json cameras = nlohmann::json::array();
  for (size_t i = 0; i < cameras_.size(); ++i) {
    const ServedCamera& c = cameras_[i];
    cameras.push_back({{"name", c.name}, {"uri", c.uri}, {"id", c.camera_id},
                       {"role", std::string(CameraRoleName(rig().cameras[i].role))},
                       {"roi", {0, 0, c.width, c.height}},
                       {"exposure_s", impl_->renderer->scene().exposure_s}});
  }
  return {{"version", 1}, {"output", output}, {"frame_rate_hz", frame_rate_hz},
          {"frame_count", frame_count}, {"trigger", {{"uri", "software:"}}},
          {"cameras", cameras}};
}

}  // namespace footscan
