// agnav cache stats FILE | agnav cache show FILE KEY
#include <cstdio>

#include "agent/cached_policy.h"
#include "cli/command.h"

namespace agnav::cli {

void AddCacheCommands(CLI::App* app, const GlobalFlags& flags, int* exit_code) {
  CLI::App* cache = app->add_subcommand("cache", "inspect a response cache");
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
    ASSIGN_OR_RETURN(Json request, agent::RequestAsSent(entry->envelope, c.get()));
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
}

}  // namespace agnav::cli
