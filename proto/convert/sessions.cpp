#include "convert/sessions.h"

#include <cstdint>

#include "convert/maps.h"
#include "convert/status.h"

namespace semmap::convert {

void sessionInfoToProto(const server::SessionSummary& s, v1::SessionInfo* out) {
  out->set_session_id(s.id);
  out->set_tenant(s.owner);
  out->set_model(s.model);
  out->set_model_version(s.model_version);
  classTableToProto(s.classes, out->mutable_classes());
  out->set_voxel_size_m(s.voxel_size_m);
  out->set_free_space_mode(freeSpaceModeToProto(s.free_space_mode));
  out->set_voxels(s.voxels);
  out->set_memory_bytes(s.memory_bytes);
  out->set_frames_fused(s.frames_fused);
  out->set_frames_rejected(s.frames_rejected);
  out->set_idle_s(s.idle_s);
  out->set_created_unix_s(s.created_unix_s);
  out->set_active_streams(static_cast<std::uint32_t>(s.active_streams));
  out->set_imported(s.imported);
  out->set_label_stride(static_cast<std::uint32_t>(s.label_stride));
  if (s.floor.up_W.has_value() || s.floor.floor_height_m.has_value())
    floorToProto(s.floor, out->mutable_floor());
  out->set_last_sequence(s.last_sequence);
  out->set_persisted(s.persisted);
  out->set_read_only(s.read_only);
  if (!s.persistence_error.empty()) out->set_persistence_error(s.persistence_error);
}

void modelInfoToProto(const server::Model& m, v1::ModelInfo* out) {
  out->set_name(m.name);
  out->set_version(m.version);
  out->set_file(m.file);
  classTableToProto(m.forest->classes(), out->mutable_classes());
  for (const auto& [k, v] : m.parameters()) (*out->mutable_parameters())[k] = v;
}

void scanReportToProto(const server::ModelRegistry::ScanReport& report,
                       v1::ReloadModelsResponse* out) {
  for (const auto& m : report.models) modelInfoToProto(*m, out->add_models());
  for (const auto& e : report.errors) {
    auto* err = out->add_errors();
    err->set_file(e.file);
    err->set_code(codeToProto(e.status.code()));
    err->set_message(e.status.message());
  }
}

}  // namespace semmap::convert
