// agnav cache stats FILE | show FILE KEY | verify FILE | salvage FILE OUT
#include <cstdio>

#include "cli/command.h"
#include "vlm/cached_policy.h"

namespace agnav::cli {

void AddCacheCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* cache = app->add_subcommand("cache", "inspect, verify or salvage a response cache");
  cache->require_subcommand(1);
  auto path = std::make_shared<std::string>();
  auto key = std::make_shared<std::string>();
  CLI::App* stats = cache->add_subcommand("stats", "entries, bytes and hits");
  stats->add_option("file", *path, "cache file (.sqlite)")->required()->check(CLI::ExistingFile);
  Bind(stats, flags, exit_code, [path]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(auto c, store::ResponseCache::Open(*path, /*create=*/false));
    ASSIGN_OR_RETURN(store::CacheStats s, c->Stats());
    std::fprintf(stderr, "%s: %lld responses (%lld bytes), %lld images (%lld bytes), %lld hits\n",
                 path->c_str(), (long long)s.entries, (long long)s.response_bytes,
                 (long long)s.images, (long long)s.image_bytes, (long long)s.hits);
    Json j = s.ToJson();
    j["file"] = *path;
    return Outcome{j};
  });
  CLI::App* show = cache->add_subcommand("show", "the request as sent and its response");
  show->add_option("file", *path, "cache file (.sqlite)")->required()->check(CLI::ExistingFile);
  show->add_option("key", *key, "cache key (SHA-256 hex)")->required();
  Bind(show, flags, exit_code, [path, key]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(auto c, store::ResponseCache::Open(*path, /*create=*/false));
    ASSIGN_OR_RETURN(auto entry, c->Get(*key, /*peek=*/true));
    if (!entry) return Status::NotFound(*path + ": no entry " + *key);
    ASSIGN_OR_RETURN(Json request, vlm::RequestAsSent(entry->envelope, c.get()));
    Json j = {{"key", *key},
              {"request", request},
              {"response", Json::parse(entry->response, nullptr, false)},
              {"usage", entry->usage},
              {"latency_s", entry->latency_s},
              {"attempts", entry->attempts},
              {"created_at", entry->created_at},
              {"hits", entry->hits}};
    std::fprintf(stderr, "%s\n", j.dump(2).c_str());
    return Outcome{j};
  });
  CLI::App* verify = cache->add_subcommand(
      "verify", "SQLite's integrity check and a read of every entry; exit 1 when damaged");
  verify->add_option("file", *path, "cache file (.sqlite)")->required()->check(CLI::ExistingFile);
  Bind(verify, flags, exit_code, [path]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(store::CacheVerifyReport r, store::ResponseCache::Verify(*path));
    std::fprintf(stderr, "%s: %s; %lld responses and %lld images read whole\n", path->c_str(),
                 r.ok() ? "ok" : "damaged", (long long)r.entries, (long long)r.images);
    for (const std::string& p : r.problems) std::fprintf(stderr, "  %s\n", p.c_str());
    if (!r.ok()) {
      std::fprintf(stderr, "  agnav cache salvage %s NEW.sqlite copies what can be read\n",
                   path->c_str());
    }
    Json j = r.ToJson();
    j["file"] = *path;
    return Outcome{j, r.ok() ? kExitOk : kExitError};
  });
  auto out = std::make_shared<std::string>();
  CLI::App* salvage = cache->add_subcommand(
      "salvage", "copy every readable, consistent entry of a damaged cache into a new one");
  salvage->add_option("file", *path, "damaged cache file")->required()->check(CLI::ExistingFile);
  salvage->add_option("out", *out, "new cache file (must not exist)")->required();
  Bind(salvage, flags, exit_code, [path, out]() -> Result<Outcome> {
    ASSIGN_OR_RETURN(store::CacheSalvageReport r, store::ResponseCache::Salvage(*path, *out));
    std::fprintf(stderr,
                 "%s -> %s: %lld responses and %lld images copied; %lld responses and %lld "
                 "images lost (a run asks for those again)\n",
                 path->c_str(), out->c_str(), (long long)r.entries, (long long)r.images,
                 (long long)r.entries_lost, (long long)r.images_lost);
    Json j = r.ToJson();
    j["from"] = *path;
    j["out"] = *out;
    return Outcome{j};
  });
}

}  // namespace agnav::cli
