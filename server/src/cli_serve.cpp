#include "cli_serve.h"

#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "api.h"
#include "cli_common.h"
#include "herdlab/jobs/running/pool.h"
#include "herdlab/jobs/storage/storage.h"
#include "http_server.h"
#include "install_layout.h"
#include "security.h"

namespace herdlab::cli {
namespace {

struct ServeFlags {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string db = "data/herdlab.db";
  int workers = 2;
  std::string web = defaultWebDir();  // next to the executable (install_layout.h)
  bool web_given = false;  // --web on the command line (the default may be missing: then no dashboard)
  std::string token;
  std::string token_file;
  std::vector<std::string> allow_hosts;
  int max_trial_requests = 8;
  long max_spec_trials = jobs::SpecLimits{}.trials;
  double max_spec_body_seconds = jobs::SpecLimits{}.body_seconds;
  int max_connections = server::ServerOptions{}.max_connections;
  int max_handlers = server::ServerOptions{}.max_handlers;
  int max_downloads = server::ServerOptions{}.max_downloads;
  double request_timeout_s = 10;
  int http_nice = 0;
  int worker_nice = 0;
  int checkpoint_idle_s = 10;  // seconds without a commit after which the log goes into the database file
};

// The numeric flags, each in its range (a message for the first that is not).
bool flagsInRange(const ServeFlags& f) {
  if (f.port < 0 || f.port > 65535) {
    std::cerr << "herdlab serve: --port: must be in [0, 65535]\n";
    return false;
  }
  if (f.max_connections < 1) {
    std::cerr << "herdlab serve: --max-connections: must be >= 1\n";
    return false;
  }
  if (f.max_handlers < 1 || f.max_handlers > 4096 || f.max_downloads < 1 || f.max_downloads > 4096) {
    std::cerr << "herdlab serve: --max-handlers and --max-downloads: must be in [1, 4096]\n";
    return false;
  }
  if (f.workers < 1 || f.workers > 256) {
    std::cerr << "herdlab serve: --workers: must be in [1, 256]\n";
    return false;
  }
  if (f.max_trial_requests < 1) {
    std::cerr << "herdlab serve: --max-trial-requests: must be >= 1\n";
    return false;
  }
  if (f.max_spec_trials < 0 || !(f.max_spec_body_seconds >= 0)) {
    std::cerr << "herdlab serve: --max-spec-trials and --max-spec-body-seconds: must be >= 0 (0: no bound)\n";
    return false;
  }
  return true;
}

// The address to listen on; beyond loopback, changes need a token: an open API is not
// served to the network.
std::optional<boost::asio::ip::address> listenAddress(const ServeFlags& f, const std::string& token) {
  boost::asio::ip::address address;
  try {
    address = server::resolveHost(f.host);
  } catch (const std::exception& e) {
    std::cerr << "herdlab serve: " << e.what() << "\n";
    return std::nullopt;
  }
  if (!address.is_loopback() && token.empty()) {
    std::cerr << "herdlab serve: --host " << f.host
              << ": serving beyond loopback needs a token (--token or HERDLAB_TOKEN) for every change\n";
    return std::nullopt;
  }
  return address;
}

// The dashboard's folder ("" to serve the API only); nullopt if --web names none.
std::optional<std::string> dashboardDir(const ServeFlags& f) {
  std::string web = f.web;
  std::error_code ec;
  if (!web.empty() && !std::filesystem::is_directory(web, ec)) {
    if (f.web_given) {
      std::cerr << "herdlab serve: --web " << web << ": no such folder (the dashboard's files: index.html, css/, js/, vendor/)\n";
      return std::nullopt;
    }
    std::cerr << "herdlab serve: note: no dashboard (" << web << " is not there; --web DIR names its folder); serving the API only\n";
    web.clear();
  } else if (web.empty()) {
    std::cerr << "herdlab serve: note: no dashboard (none installed next to this executable; --web DIR names its folder); "
                 "serving the API only\n";
  }
  return web;
}

bool allowHostsValid(const ServeFlags& f) {
  for (const std::string& h : f.allow_hosts) {
    std::string name, port;
    if (!server::splitAuthority(h, name, port) || !port.empty()) {
      std::cerr << "herdlab serve: --allow-host " << h << ": must be a host name or address, without a port\n";
      return false;
    }
  }
  return true;
}

// A token shorter than this is refused: it could be guessed.
constexpr std::size_t kMinTokenLength = 16;

// Seconds between checkpoints while the server is busy (an idle one checkpoints after
// --checkpoint-idle seconds without a commit, emptying the log).
constexpr int kBusyCheckpointSeconds = 60;

// Serves until SIGINT or SIGTERM.
int serve(const ServeFlags& f, const std::string& token, const boost::asio::ip::address& address, const std::string& web);

// The token from --token-file (its first line), HERDLAB_TOKEN or --token (with a warning:
// every local user can read a command line); nullopt after a message when it is unusable.
std::optional<std::string> tokenOf(const ServeFlags& f) {
  if (!f.token.empty() && !f.token_file.empty()) {
    std::cerr << "herdlab serve: --token and --token-file: give one of them\n";
    return std::nullopt;
  }
  std::string token = f.token;
  if (!f.token_file.empty()) {
    std::ifstream in(f.token_file);
    if (!in || !std::getline(in, token)) {
      std::cerr << "herdlab serve: --token-file " << f.token_file << ": cannot be read\n";
      return std::nullopt;
    }
    const std::size_t from = token.find_first_not_of(" \t\r"), to = token.find_last_not_of(" \t\r");
    token = from == std::string::npos ? std::string() : token.substr(from, to - from + 1);
    if (token.empty()) {
      std::cerr << "herdlab serve: --token-file " << f.token_file << ": its first line is empty (no token)\n";
      return std::nullopt;
    }
  } else if (!token.empty()) {
    std::cerr << "herdlab serve: warning: --token can be read by every user of this machine (ps, /proc/PID/cmdline); "
                 "give it in HERDLAB_TOKEN or in a file with --token-file instead\n";
  } else if (const char* env = std::getenv("HERDLAB_TOKEN")) {
    token = env;
  }
  if (!token.empty() && token.size() < kMinTokenLength) {
    std::cerr << "herdlab serve: the token has " << token.size() << " characters; it must have at least " << kMinTokenLength
              << " (e.g. head -c 24 /dev/urandom | base64)\n";
    return std::nullopt;
  }
  return token;
}

int runServe(const ServeFlags& f) {
  if (!flagsInRange(f)) return kExitUsage;
  const std::optional<std::string> read_token = tokenOf(f);
  if (!read_token) return kExitUsage;
  const std::string token = *read_token;
  const std::optional<boost::asio::ip::address> address = listenAddress(f, token);
  if (!address) return kExitUsage;
  const std::optional<std::string> web = dashboardDir(f);
  if (!web || !allowHostsValid(f)) return kExitUsage;
  return serve(f, token, *address, *web);
}

int serve(const ServeFlags& f, const std::string& token, const boost::asio::ip::address& address, const std::string& web) {
  // SIGINT and SIGTERM are taken by sigtimedwait below, in this thread only
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  // a request waits at most about 2 s for a database another process holds (then 503);
  // the workers wait as long as it takes
  jobs::Storage storage(f.db, jobs::StorageOptions{std::chrono::milliseconds(2000)});  // created and migrated
  jobs::PoolOptions po;
  po.workers = f.workers;
  po.worker_nice = f.worker_nice;
  jobs::Pool pool(storage, po);
  const int resumed = pool.resumeUnfinished();
  server::ApiOptions ao;
  ao.access.token = token;
  // Host may name the address it listens on (as given and as resolved), and the --allow-host names
  ao.access.hosts = f.allow_hosts;
  ao.access.hosts.push_back(f.host);
  ao.access.hosts.push_back(address.to_string());
  ao.access.any_ip = address.is_unspecified();
  ao.web_dir = web;
  ao.workers = f.workers;
  ao.max_trial_requests = f.max_trial_requests;
  ao.spec_limits = {f.max_spec_trials, f.max_spec_body_seconds};
  server::Api api(storage, pool, ao);
  server::ServerOptions so;
  so.host = address.to_string();
  so.port = static_cast<unsigned short>(f.port);
  so.max_connections = f.max_connections;
  so.max_handlers = f.max_handlers;
  so.max_downloads = f.max_downloads;
  so.request_timeout_ms = static_cast<int>(f.request_timeout_s * 1000);
  so.connection_nice = f.http_nice;
  server::HttpServer http(api, so);
  try {
    http.start();
  } catch (const std::exception& e) {
    std::cerr << "herdlab serve: " << e.what() << "\n";
    return kExitFailure;
  }
  std::ostringstream line;  // one write: readers of the log see the whole line at once
  const std::string url_host = f.host.find(':') != std::string::npos ? "[" + f.host + "]" : f.host;  // IPv6 in brackets
  line << "herdlab: serving on http://" << url_host << ":" << http.port() << " (database " << storage.path() << ", "
       << f.workers << (f.workers == 1 ? " worker, " : " workers, ") << resumed
       << (resumed == 1 ? " experiment resumed" : " experiments resumed") << (token.empty() ? "" : ", token required for changes")
       << (web.empty() ? ", no dashboard" : "") << ")\n";
  std::cerr << line.str() << std::flush;

  // Until a signal: the write-ahead log is copied into the database file when the server
  // has been idle a while (and, while it is busy, about every minute), so that the file
  // alone holds every experiment (SQLite itself does so only past 1,000 log pages).
  int sig = 0;
  auto last_checkpoint = std::chrono::steady_clock::now();
  bool checkpoint_failed = false;
  for (;;) {
    const timespec wait{2, 0};
    sig = sigtimedwait(&signals, nullptr, &wait);
    if (sig == SIGINT || sig == SIGTERM) break;
    jobs::Pool::releaseFreedMemory();  // what finished experiments held, back to the system
    // statuses the database refused (read-only, a failing or full disk): stored once it takes them
    if (storage.heldStatuses() > 0 && storage.storeHeldStatuses() == 0)
      std::cerr << "herdlab: the database takes writes again: every experiment's status is stored\n";
    if (!storage.uncheckpointed()) continue;
    const bool idle = storage.sinceLastWrite() > std::chrono::seconds(f.checkpoint_idle_s);
    const bool due = std::chrono::steady_clock::now() - last_checkpoint >= std::chrono::seconds(kBusyCheckpointSeconds);
    if (!(idle && !checkpoint_failed) && !due) continue;  // after a failure: once a minute
    try {
      // false: a reader or another process held it; like a failure, tried again in a minute
      checkpoint_failed = !storage.checkpoint(/*truncate=*/idle);
    } catch (const std::exception& e) {
      if (!checkpoint_failed) std::cerr << "herdlab: checkpoint of " << storage.path() << " failed (tried again every minute): " << e.what() << "\n";
      checkpoint_failed = true;
    }
    last_checkpoint = std::chrono::steady_clock::now();
  }
  std::cerr << "herdlab: " << (sig == SIGINT ? "SIGINT" : "SIGTERM") << ": stopping" << std::endl;
  http.stop();      // no new requests; open streams end
  pool.shutdown();  // running trials stop; what finished is committed; the next start resumes
  std::cerr << "herdlab: stopped" << std::endl;
  return kExitOk;
}

}  // namespace

std::function<int()> addServeCommand(CLI::App& app) {
  auto f = std::make_shared<ServeFlags>();
  CLI::App* cmd = app.add_subcommand("serve", "Serve the REST API and the dashboard");
  cmd->add_option("--host", f->host, "Address to listen on")->capture_default_str();
  cmd->add_option("--port", f->port, "Port (0: any free port, printed at start)")->capture_default_str();
  cmd->add_option("--db", f->db, "SQLite database (created and migrated if missing)")->capture_default_str();
  cmd->add_option("--workers", f->workers, "Simulation worker threads")->capture_default_str();
  cmd->add_option_function<std::string>(
         "--web", [f](const std::string& dir) { f->web = dir, f->web_given = true; }, "Folder of the dashboard's static files")
      ->default_str(f->web);
  cmd->add_option("--allow-host", f->allow_hosts,
                  "A name this server may be reached by, besides localhost and its address (repeatable; e.g. behind a proxy)")
      ->allow_extra_args(false);
  cmd->add_option("--max-trial-requests", f->max_trial_requests, "POST /trials requests running at once (more get 503)")
      ->capture_default_str();
  cmd->add_option("--max-spec-trials", f->max_spec_trials, "Trials one submitted experiment may have in all (0: no bound)")
      ->capture_default_str();
  cmd->add_option("--max-spec-body-seconds", f->max_spec_body_seconds,
                  "Simulated body-seconds (trials x duration x bodies) one submitted experiment may have (0: no bound)")
      ->capture_default_str();
  cmd->add_option("--token-file", f->token_file,
                  "Require 'Authorization: Bearer TOKEN' for changes, TOKEN the first line of this file (or set HERDLAB_TOKEN)");
  cmd->add_option("--token", f->token, "The token itself (visible to every local user: prefer --token-file or HERDLAB_TOKEN)");
  cmd->add_option("--max-connections", f->max_connections, "Open connections at most (idle ones and event streams hold no thread)")
      ->capture_default_str();
  cmd->add_option("--max-handlers", f->max_handlers, "Requests answered at once, a thread each (more wait their turn)")
      ->capture_default_str();
  cmd->add_option("--max-downloads", f->max_downloads, "CSV downloads sent at once, a thread each apart from --max-handlers (more wait)")
      ->capture_default_str();
  cmd->add_option("--request-timeout", f->request_timeout_s, "Seconds a request may take to arrive (slow clients are dropped)")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  cmd->add_option("--worker-nice", f->worker_nice, "Niceness of the simulation workers (0-19; the API answers first)")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
  cmd->add_option("--http-nice", f->http_nice, "Niceness of the threads that answer requests (0-19; higher: simulation first)")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
  cmd->add_option("--checkpoint-idle", f->checkpoint_idle_s,
                  "Seconds without a commit after which the log is copied into the database file (1-3600)")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();
  return [f] { return runServe(*f); };
}

}  // namespace herdlab::cli
