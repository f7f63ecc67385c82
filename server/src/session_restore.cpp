// SessionDurability's restore side: a session loaded from its snapshot and
// journal (on its first call in a cluster, at start without one), apart from
// the write side in session_durability.cpp.
#include <algorithm>
#include <chrono>
#include <future>

#include <spdlog/spdlog.h>

#include "semmap/core/file_system.h"
#include "semmap/core/parallel.h"
#include "semmap/core/timer.h"
#include "semmap/persist/update_codec.h"
#include "semmap/server/auth.h"
#include "semmap/server/service_context.h"
#include "semmap/server/session_durability.h"

namespace semmap::server {

Result<std::shared_ptr<Session>> SessionDurability::load(const std::string& id,
                                                         std::int64_t generation) {
  Stopwatch watch;
  SEMMAP_ASSIGN_OR_RETURN(persist::SessionStore::Loaded loaded,
                          store_->load(id, static_cast<std::uint64_t>(generation)));
  const std::string where = store_->sessionFolder(id);
  SEMMAP_ASSIGN_OR_RETURN(SemanticMap map, SemanticMap::deserialize(loaded.map_bytes, where));
  loaded.map_bytes.clear();
  loaded.map_bytes.shrink_to_fit();
  persist::SessionMetadata& meta = loaded.meta;
  std::uint64_t replayed = 0;
  bool replay_stopped = false;
  for (const persist::JournalRecord& record : loaded.records) {
    Status s = okStatus();
    if (record.type != static_cast<std::uint32_t>(persist::RecordType::kFrameUpdate)) {
      s = invalidArgumentError("unknown record type " + std::to_string(record.type));
    } else {
      Result<persist::FrameRecord> frame = persist::decodeFrameRecord(record.payload);
      Result<MapFrameUpdate> update =
          frame.isOk() ? persist::decodeUpdate(frame->update_bytes) : frame.status();
      s = update.isOk() ? map.applyUpdate(*update) : update.status();
      if (s.isOk()) {
        ++meta.frames_fused;
        meta.last_frame_sequence = std::max(meta.last_frame_sequence, frame->frame_sequence);
      }
    }
    if (!s.isOk()) {
      // A record that passed its CRC but cannot be applied (written by a
      // newer build?): stop here, never apply a later one without it.
      spdlog::warn(
          "[session {}] journal record {} cannot be replayed ({}); restored through "
          "record {}, later records are dropped",
          id, record.sequence, s.toString(), record.sequence - 1);
      replay_stopped = true;
      break;
    }
    ++replayed;
  }
  std::shared_ptr<const Model> model;
  if (!meta.model.empty()) {
    Result<std::shared_ptr<const Model>> found = ctx_.models.find(meta.model);
    if (found.isOk()) {
      model = std::move(found).value();
    } else if (!meta.imported) {
      spdlog::warn(
          "[session {}] model '{}' is not loaded: the session answers queries but "
          "refuses frames until it is restored with the model present",
          id, meta.model);
    }
  }
  FloorOptions floor;
  floor.up_W = meta.up_W;
  floor.floor_height_m = meta.floor_height_m;
  if (const Status s = floor.validate(); !s.isOk()) {
    return dataLossError(id + ": the snapshot's floor is not valid: " + s.message());
  }
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session,
                          ctx_.sessions.create(meta.owner, Session::idOfKey(meta.owner, id),
                                               std::move(model), std::move(map), meta.imported,
                                               std::max(1, meta.label_stride), std::move(floor)));
  session->restoreCounters(meta.frames_fused, meta.frames_rejected, meta.created_unix_s);
  session->setLastFrameSequence(meta.last_frame_sequence);
  session->setSavedName(meta.saved_name);
  session->setLastSnapshotS(
      std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count());
  session->setLog(loaded.log);
  // The journal's unreplayable records are folded away with a snapshot.
  if (replay_stopped) (void)snapshot(*session, "restore");
  // A new owner folds what it replayed into a snapshot of its own
  // generation at once, so the previous owner's files are behind it.
  if (!replay_stopped && generation != 0 && replayed > 0) (void)snapshot(*session, "takeover");
  spdlog::info("[session {}] restored: {} frames fused, {} replayed from the journal, {:.0f} ms",
               id, meta.frames_fused, replayed, watch.elapsedMs());
  return session;
}

void SessionDurability::restoreAll() {
  Stopwatch watch;
  const ServerOptions& o = ctx_.options;
  Result<std::vector<std::string>> ids = store_->list();
  if (!ids.isOk()) {
    spdlog::error("restore: listing {} failed: {}", o.data_dir, ids.status().toString());
    restoring_.store(false);
    return;
  }
  applyRetention();
  // Most recently used first; beyond max-sessions the rest load on use.
  std::vector<std::pair<double, std::string>> candidates;
  for (const std::string& id : *ids) {
    // A replica restores only what it owns, and owns nothing yet: each
    // session comes back on its first call (find()).
    if (ownership_) break;
    if (!ctx_.environment.restore_policy->shouldRestore(id)) continue;
    Result<double> t = store_->snapshotTimeUnixS(id);
    if (t.isOk()) candidates.emplace_back(*t, id);
  }
  std::sort(candidates.begin(), candidates.end(), std::greater<>());
  if (static_cast<int>(candidates.size()) > o.max_sessions) {
    spdlog::info(
        "restore: {} sessions in {}, restoring the {} most recent (max-sessions); the "
        "others load on first use",
        candidates.size(), o.data_dir, o.max_sessions);
    candidates.resize(static_cast<std::size_t>(o.max_sessions));
  }
  std::atomic<int> restored{0};
  parallelFor(0, candidates.size(), resolveThreadCount(o.threads), [&](std::size_t i, int) {
    const std::string& id = candidates[i].second;
    Result<std::shared_ptr<Session>> s = load(id, 0);
    if (s.isOk()) {
      restored.fetch_add(1);
    } else {
      spdlog::error("[session {}] not restored (its files stay in {}): {}", id,
                    store_->sessionFolder(id), s.status().toString());
    }
  });
  spdlog::info("restore: {} of {} sessions from {} (policy '{}', fsync {}) in {:.0f} ms",
               restored.load(), candidates.size(), o.data_dir,
               ownership_ ? std::string_view("cluster: on first call")
                          : ctx_.environment.restore_policy->name(),
               persist::toString(o.fsync_policy), watch.elapsedMs());
  restoring_.store(false);
}

}  // namespace semmap::server
