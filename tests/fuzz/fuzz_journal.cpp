// The persistence readers: a session journal (parseJournal) and a snapshot
// (decodeSnapshot). The first byte picks the reader; the rest is the file.
#include <string>

#include "fuzz_target.h"
#include "semmap/core/check.h"
#include "semmap/persist/journal.h"
#include "semmap/persist/snapshot.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace semmap;
  using namespace semmap::persist;
  if (size == 0) return 0;
  const std::string_view bytes = fuzz::asText(data + 1, size - 1);
  if (data[0] % 2 == 0) {
    Result<JournalContents> journal = parseJournal(bytes, "fuzz");
    if (!journal.isOk()) return 0;
    SEMMAP_CHECK(journal->valid_bytes <= bytes.size()) << "valid prefix beyond the input";
    SEMMAP_CHECK(journal->valid_bytes + journal->tail.dropped_bytes == bytes.size())
        << "valid prefix and dropped tail do not add up to the input";
    // The valid prefix is exactly what the writer would have produced.
    const std::size_t header_bytes =
        journal->version == 1 ? kJournalHeaderBytesV1 : kJournalHeaderBytes;
    if (journal->valid_bytes >= header_bytes) {
      // Version 1's header is a constant; version 2's carries the generation.
      std::string again = journal->version == 1 ? std::string(bytes.substr(0, header_bytes))
                                                : encodeJournalHeader(journal->generation);
      for (std::size_t i = 0; i < journal->records.size(); ++i) {
        const JournalRecord& r = journal->records[i];
        if (i > 0) {
          SEMMAP_CHECK(r.sequence == journal->records[i - 1].sequence + 1) << "broken chain";
        }
        again += encodeJournalRecord(r.sequence, r.type, r.payload);
      }
      SEMMAP_CHECK(again == bytes.substr(0, journal->valid_bytes))
          << "the valid prefix does not re-encode to itself";
    }
  } else {
    Result<Snapshot> snapshot = decodeSnapshot(bytes, "fuzz");
    if (!snapshot.isOk()) return 0;
    Result<Snapshot> again =
        decodeSnapshot(encodeSnapshot(snapshot->meta, snapshot->map_bytes), "fuzz round trip");
    SEMMAP_CHECK(again.isOk() && again->meta == snapshot->meta &&
                 again->map_bytes == snapshot->map_bytes)
        << "a snapshot that loaded does not round-trip";
  }
  return 0;
}
