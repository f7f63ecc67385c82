#include "semmap/server/session_durability.h"

#include <algorithm>
#include <future>

#include <spdlog/spdlog.h>

#include "semmap/core/file_system.h"
#include "semmap/core/parallel.h"
#include "semmap/core/timer.h"
#include "semmap/persist/update_codec.h"
#include "semmap/server/auth.h"
#include "semmap/server/service_context.h"

namespace semmap::server {
namespace {

double unixNowS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

double steadyNowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

SessionDurability::SessionDurability(ServiceContext& context,
                                     std::unique_ptr<persist::SessionStore> store)
    : ctx_(context), store_(std::move(store)) {}

Result<std::unique_ptr<SessionDurability>> SessionDurability::open(ServiceContext& context) {
  const ServerOptions& options = context.options;
  SEMMAP_RETURN_IF_ERROR(
      checkWritableDirectory(*context.environment.file_system, options.data_dir, /*create=*/false)
          .withContext("--data-dir " + options.data_dir));
  persist::SessionStore::Options store_options;
  store_options.data_dir = options.data_dir;
  store_options.fsync_policy = options.fsync_policy;
  SEMMAP_ASSIGN_OR_RETURN(
      std::unique_ptr<persist::SessionStore> store,
      persist::SessionStore::open(context.environment.file_system, store_options));
  return std::unique_ptr<SessionDurability>(new SessionDurability(context, std::move(store)));
}

Status SessionDurability::checkRestored() const {
  if (restoring()) return unavailableError("server is restoring its sessions; retry shortly");
  return okStatus();
}

namespace {

// A session key (Session::keyOf): an id, or "<tenant>~<id>".
bool validKey(const std::string& key) {
  const auto tilde = key.find('~');
  if (tilde == std::string::npos) return SessionManager::validateId(key).isOk();
  return validateTenant(std::string_view(key).substr(0, tilde)).isOk() &&
         SessionManager::validateId(key.substr(tilde + 1)).isOk();
}

}  // namespace

Result<std::shared_ptr<Session>> SessionDurability::find(const std::string& id,
                                                         SessionAccess access) {
  SEMMAP_RETURN_IF_ERROR(checkRestored());
  Result<std::shared_ptr<Session>> found = ctx_.sessions.get(id, access);
  if (found.isOk() && ownership_) {
    // A copy from a lease that has gone (stalled, etcd away) may be stale:
    // another replica may have written the session since.
    const std::shared_ptr<persist::SessionLog> log = (*found)->log();
    const Status owned =
        log ? ownership_->checkOwned(id, static_cast<std::int64_t>(log->generation())) : okStatus();
    if (!owned.isOk()) {
      evict(*found, owned.message());
      found = notFoundError("session '" + id + "' was given up");
    }
  }
  if (found.isOk() || found.status().code() != StatusCode::kNotFound) return found;
  if (!validKey(id)) return found;
  std::lock_guard<std::mutex> lock(load_mutex_);
  found = ctx_.sessions.get(id, access);
  if (found.isOk() || !store_->contains(id)) return found;
  SEMMAP_RETURN_IF_ERROR(ctx_.checkRunning());
  std::int64_t generation = 0;
  if (ownership_) {
    // Restore on first call, of what this replica can own: a session a
    // live peer holds is refused with its address.
    SEMMAP_ASSIGN_OR_RETURN(generation, ownership_->acquire(id));
  }
  Result<std::shared_ptr<Session>> loaded = load(id, generation);
  if (!loaded.isOk() && ownership_) ownership_->release(id);
  return loaded;
}

void SessionDurability::evict(const std::shared_ptr<Session>& session, std::string_view why) {
  spdlog::warn("[session {}] unloaded without a snapshot: {}", session->id(), why);
  (void)ctx_.sessions.close(session->key());
}

Status SessionDurability::joinCluster(const std::string& advertise_address) {
  OwnershipOptions o;
  o.etcd.endpoint = ctx_.options.etcd_endpoint;
  o.advertise_address = advertise_address;
  o.lease_ttl_s = ctx_.options.lease_ttl_s;
  SEMMAP_ASSIGN_OR_RETURN(ownership_, SessionOwnership::start(o));
  ownership_->onLeaseLost([this] {
    for (const std::shared_ptr<Session>& s : ctx_.sessions.list())
      evict(s, "this replica's etcd lease was lost");
  });
  spdlog::info("cluster: replica {} with etcd {} (lease {} s); sessions load on their first call",
               advertise_address, o.etcd.endpoint, o.lease_ttl_s);
  return okStatus();
}

void SessionDurability::leaveCluster() {
  if (ownership_) ownership_->releaseAll();
}

std::size_t SessionDurability::ownedSessions() const {
  return ownership_ ? ownership_->ownedCount() : 0;
}

bool SessionDurability::holdsUnloaded(const std::string& id) const {
  return !id.empty() && store_->contains(id) && !ctx_.sessions.get(id, SessionAccess::kPeek).isOk();
}

persist::SessionMetadata SessionDurability::metadataOf(Session& s) {
  persist::SessionMetadata m;
  // The folder's name: ids are scoped per owner.
  m.session_id = s.key();
  m.owner = s.owner();
  if (s.model()) {
    m.model = s.model()->name;
  } else if (!s.imported()) {
    s.readMap([&](const SemanticMap& map) { m.model = map.model().name; });
  }
  const Session::Counters c = s.counters();
  m.label_stride = s.labelStride();
  m.up_W = s.floor().up_W;
  m.floor_height_m = s.floor().floor_height_m;
  m.imported = s.imported();
  m.created_unix_s = s.createdUnixS();
  m.frames_fused = c.frames_fused;
  m.frames_rejected = c.frames_rejected;
  m.last_frame_sequence = s.lastFrameSequence();
  m.saved_name = s.savedName();
  return m;
}

Status SessionDurability::persistNew(Session& session) {
  std::int64_t generation = 0;
  if (ownership_) {
    Result<std::int64_t> acquired = ownership_->acquire(session.key());
    if (!acquired.isOk()) {
      return Status(
          acquired.status().code(),
          "session '" + session.id() + "' cannot be created here: " + acquired.status().message());
    }
    generation = *acquired;
  }
  const std::string bytes = session.readMap([](const SemanticMap& map) { return map.serialize(); });
  Result<std::shared_ptr<persist::SessionLog>> log =
      store_->create(metadataOf(session), bytes, static_cast<std::uint64_t>(generation));
  if (!log.isOk() && ownership_) ownership_->release(session.key());
  if (!log.isOk()) {
    return Status(log.status().code(),
                  "session '" + session.id() + "' cannot be persisted: " + log.status().message());
  }
  session.setLastSnapshotS(steadyNowS());
  session.setLog(std::move(log).value());
  return okStatus();
}

void SessionDurability::remove(const std::string& id) {
  if (const Status removed = store_->remove(id); !removed.isOk())
    spdlog::error("[session {}] removing its files failed: {}", id, removed.toString());
  if (ownership_) ownership_->release(id);
}

Status SessionDurability::checkWritable(const Session& session) const {
  const std::shared_ptr<persist::SessionLog> log = session.log();
  if (!log) return unavailableError("session '" + session.id() + "' is not persisted yet; retry");
  if (ownership_) {
    SEMMAP_RETURN_IF_ERROR(
        ownership_->checkOwned(session.key(), static_cast<std::int64_t>(log->generation())));
  }
  if (const Status failure = log->failure(); !failure.isOk()) {
    return Status(failure.code(), "session '" + session.id() +
                                      "' is read-only after a disk error (queries still work; "
                                      "SaveMap retries the snapshot): " +
                                      failure.message());
  }
  return okStatus();
}

Status SessionDurability::fuse(Session& session, std::uint64_t frame_sequence,
                               const RgbdFrame& frame, const ClassProbabilityImage& probabilities,
                               IntegrationStats* stats) {
  const std::shared_ptr<persist::SessionLog> log = session.log();
  // Prepare outside the writer lock (queries go on), journal, then apply:
  // what the map applies is exactly what a replay will.
  SEMMAP_ASSIGN_OR_RETURN(const MapFrameUpdate* update,
                          session.prepareUpdate(frame, probabilities, stats));
  // Before the journal: a frame refused for memory leaves no record.
  SEMMAP_RETURN_IF_ERROR(session.checkMemoryFor(*update, ctx_.options.max_session_memory_bytes));
  const std::string encoded = persist::encodeUpdate(*update);
  Result<std::uint64_t> record = log->appendFrame(frame_sequence, encoded);
  if (!record.isOk()) {
    spdlog::error("[session {}] journal write failed, the session is read-only: {}", session.id(),
                  record.status().toString());
    return Status(record.status().code(), "session '" + session.id() +
                                              "' is read-only after a disk error (the frame was "
                                              "not fused; queries still work): " +
                                              record.status().message());
  }
  return session.applyUpdate(*update, stats);
}

Status SessionDurability::snapshot(Session& session, std::string_view why) {
  const std::shared_ptr<persist::SessionLog> log = session.log();
  if (!log || session.closed()) return okStatus();
  if (ownership_) {
    // A replica that lost the session writes none of its files.
    SEMMAP_RETURN_IF_ERROR(
        ownership_->checkOwned(session.key(), static_cast<std::int64_t>(log->generation())));
  }
  Stopwatch watch;
  persist::SessionMetadata meta = metadataOf(session);
  const std::string bytes = session.readMap([](const SemanticMap& map) { return map.serialize(); });
  const std::uint64_t records = log->recordsSinceSnapshot();
  const Status s = log->snapshot(std::move(meta), bytes);
  session.setLastSnapshotS(steadyNowS());
  if (!s.isOk()) {
    spdlog::error("[session {}] snapshot ({}) failed, the session is read-only: {}", session.id(),
                  why, s.toString());
    return s;
  }
  spdlog::debug("[session {}] snapshot ({}): {} bytes, {} journal records folded in, {:.1f} ms",
                session.id(), why, bytes.size(), records, watch.elapsedMs());
  return okStatus();
}

Status SessionDurability::snapshotInLane(const std::shared_ptr<Session>& session,
                                         std::string_view why) {
  if (!session->log()) return okStatus();
  auto done = std::make_shared<std::promise<Status>>();
  std::future<Status> result = done->get_future();
  std::shared_ptr<Session> keep = session;
  if (!ctx_.pool.submit(session->lane(),
                        [this, keep, done, why](int) { done->set_value(snapshot(*keep, why)); })) {
    return unavailableError("server is shutting down");
  }
  return result.get();
}

void SessionDurability::maybeScheduleSnapshot(const std::shared_ptr<Session>& session,
                                              bool idle_check) {
  const std::shared_ptr<persist::SessionLog> log = session->log();
  if (!log || session->closed() || ctx_.shuttingDown()) return;
  const std::uint64_t records = log->recordsSinceSnapshot();
  if (records == 0) return;
  const ServerOptions& o = ctx_.options;
  const char* why = nullptr;
  if (o.snapshot_every_frames > 0 && records >= o.snapshot_every_frames) {
    why = "frame count";
  } else if (log->journalBytes() >= o.snapshot_journal_bytes) {
    why = "journal size";
  } else if (idle_check && o.snapshot_every_s > 0 &&
             steadyNowS() - session->lastSnapshotS() >= o.snapshot_every_s) {
    why = "interval";
  }
  if (why == nullptr || !session->tryBeginSnapshot()) return;
  std::shared_ptr<Session> keep = session;
  const bool queued = ctx_.pool.submit(session->lane(), [this, keep, why](int) {
    (void)snapshot(*keep, why);
    keep->endSnapshot();
  });
  if (!queued) session->endSnapshot();
}

void SessionDurability::housekeeping() {
  if (restoring()) return;
  unloadIdle();
  if (ownership_) handOver();
  for (const auto& s : ctx_.sessions.list()) maybeScheduleSnapshot(s, /*idle_check=*/true);
  applyRetention();
}

void SessionDurability::handOver() {
  for (const std::string& key : ownership_->handoverRequested()) {
    Result<std::shared_ptr<Session>> found = ctx_.sessions.get(key, SessionAccess::kPeek);
    if (!found.isOk()) {
      ownership_->release(key);
      continue;
    }
    const std::shared_ptr<Session> s = *found;
    const Session::Counters c = s->counters();
    // A stream still runs here: the hand-over waits until it ends.
    if (c.active_streams != 0 || c.queue_depth != 0 || !s->tryBeginSnapshot()) continue;
    const bool queued = ctx_.pool.submit(s->lane(), [this, s, key](int) {
      const std::shared_ptr<persist::SessionLog> log = s->log();
      Status snapshotted = okStatus();
      if (log && log->recordsSinceSnapshot() > 0) snapshotted = snapshot(*s, "hand-over");
      if (snapshotted.isOk() && ctx_.sessions.removeIfIdle(s)) {
        ownership_->release(key);
        spdlog::info("[session {}] handed over: a peer asked for it (its files stay in {})",
                     s->id(), store_->sessionFolder(key));
      }
      s->endSnapshot();
    });
    if (!queued) s->endSnapshot();
  }
}

void SessionDurability::unloadIdle() {
  for (const std::shared_ptr<Session>& s : ctx_.sessions.idleSessions()) {
    if (!s->tryBeginSnapshot()) continue;
    std::shared_ptr<Session> keep = s;
    // In the lane: a frame queued meanwhile runs after the snapshot, and
    // removeIfIdle then sees it and keeps the session.
    const bool queued = ctx_.pool.submit(s->lane(), [this, keep](int) {
      const std::shared_ptr<persist::SessionLog> log = keep->log();
      Status snapshotted = okStatus();
      if (log && log->recordsSinceSnapshot() > 0) snapshotted = snapshot(*keep, "idle");
      if (snapshotted.isOk() && (!log || log->failure().isOk()) &&
          ctx_.sessions.removeIfIdle(keep)) {
        ctx_.metrics.sessions_expired.fetch_add(1);
        if (ownership_) ownership_->release(keep->key());
        spdlog::info("[session {}] unloaded after {:.1f} s idle (its files stay in {})", keep->id(),
                     ctx_.options.session_idle_timeout_s, store_->sessionFolder(keep->key()));
      }
      keep->endSnapshot();
    });
    if (!queued) s->endSnapshot();
  }
}

void SessionDurability::applyRetention() {
  const auto now = std::chrono::steady_clock::now();
  if (last_retention_check_.time_since_epoch().count() != 0 &&
      now - last_retention_check_ < std::chrono::seconds(60))
    return;
  last_retention_check_ = now;
  Result<std::vector<std::string>> ids = store_->list();
  if (!ids.isOk()) return;
  const double now_unix = unixNowS();
  std::lock_guard<std::mutex> lock(load_mutex_);
  for (const std::string& id : *ids) {
    if (ctx_.sessions.get(id).isOk()) continue;  // loaded: in use
    Result<double> t = store_->snapshotTimeUnixS(id);
    if (!t.isOk() || now_unix - *t < ctx_.options.retention_s) continue;
    if (const Status s = store_->remove(id); s.isOk()) {
      spdlog::info("[session {}] files deleted: unused for {:.1f} days (--retention)", id,
                   (now_unix - *t) / 86400.0);
    } else {
      spdlog::error("[session {}] retention: {}", id, s.toString());
    }
  }
}

void SessionDurability::snapshotAll() {
  for (const std::shared_ptr<Session>& s : ctx_.sessions.list()) {
    const std::shared_ptr<persist::SessionLog> log = s->log();
    if (log && log->recordsSinceSnapshot() > 0) (void)snapshot(*s, "shutdown");
  }
  store_->syncAll();
}

}  // namespace semmap::server
