// The CSV downloads, streamed in chunks as they are read (memory does not grow with the
// table), named after the experiment.
#include <ostream>
#include <streambuf>

#include "api.h"
#include "herdlab/jobs/results/results.h"
#include "herdlab/jobs/spec/spec.h"
#include "responses.h"

namespace herdlab::server {

namespace {

// A streambuf that sends what is written to a Sink in chunks of 64 KiB.
class SinkBuf : public std::streambuf {
 public:
  explicit SinkBuf(Sink& sink) : sink_(sink) { setp(buf_, buf_ + sizeof buf_); }
  ~SinkBuf() override {
    try {
      sync();
    } catch (...) {
      // the client went away before the last chunk: nothing to do about it
    }
  }
  int sync() override { return flushBuffer() ? 0 : -1; }

 protected:
  int_type overflow(int_type ch) override {
    if (!flushBuffer()) return traits_type::eof();
    if (ch != traits_type::eof()) {
      *pptr() = static_cast<char>(ch);
      pbump(1);
    }
    return ch;
  }

 private:
  bool flushBuffer() {
    const std::ptrdiff_t n = pptr() - pbase();
    setp(buf_, buf_ + sizeof buf_);
    if (n > 0 && !sink_.write(std::string_view(buf_, static_cast<std::size_t>(n)))) throw std::runtime_error("client gone");
    return true;
  }
  Sink& sink_;
  char buf_[65536];
};

// "an evaluation", "a sweep"
std::string withArticle(const std::string& word) {
  const bool vowel = !word.empty() && std::string("aeiou").find(word[0]) != std::string::npos;
  return (vowel ? "an " : "a ") + word;
}

// attachment; filename="experiment-1-r_sum__1-trials.csv"; filename*=UTF-8''experiment-1-r%C3%A9sum%C3%A9__1-trials.csv
// (RFC 6266): letters and digits stay, other ASCII becomes '_'; the ASCII name, for old
// clients, also puts '_' for each other letter, which the UTF-8 name keeps.
std::string contentDisposition(long id, const std::string& name, const std::string& which) {
  std::string ascii, utf8;
  for (unsigned char c : name) {
    if (c >= 0x80) {
      if ((c & 0xc0) != 0x80) ascii += '_';  // one per character, not per byte
      static const char* hex = "0123456789ABCDEF";
      utf8 += '%';
      utf8 += hex[c >> 4];
      utf8 += hex[c & 15];
      continue;
    }
    const char kept = std::isalnum(c) || c == '-' || c == '_' ? static_cast<char>(c) : '_';
    ascii += kept;
    utf8 += kept;
  }
  const std::string prefix = "experiment-" + std::to_string(id) + "-", suffix = "-" + which + ".csv";
  return "attachment; filename=\"" + prefix + ascii + suffix + "\"; filename*=UTF-8''" + prefix + utf8 + suffix;
}

}  // namespace

Response Api::trialsCsv(const Call& c) { return csv(c, "trials"); }
Response Api::cellsCsv(const Call& c) { return csv(c, "cells"); }
Response Api::generationsCsv(const Call& c) { return csv(c, "generations"); }

Response Api::csv(const Call& c, const std::string& which) {
  const auto row = storage_.experiment(c.id);
  if (!row) return errorResponse(404, "no experiment " + std::to_string(c.id));
  const bool evolution = row->kind == "evolution";
  if ((which == "generations" && !evolution) || (which == "cells" && evolution))
    return errorResponse(404, withArticle(row->kind) + " experiment has no " + which + ".csv");
  Response r;
  r.content_type = "text/csv; charset=utf-8";
  r.headers.emplace_back("Content-Disposition", contentDisposition(c.id, row->name, which));
  jobs::Storage& storage = storage_;
  const jobs::ExperimentRow e = *row;
  r.stream = [&storage, e, which](Sink& sink) {
    const jobs::ExperimentSpec spec = jobs::parseSpec(e.resolved);
    SinkBuf buf(sink);
    std::ostream out(&buf);
    out.exceptions(std::ios::badbit);
    if (which == "trials") jobs::writeTrialsCsv(storage, e, spec, out);
    else if (which == "cells") jobs::writeCellsCsv(storage, e, spec, out);
    else jobs::writeGenerationsCsv(storage, e, out);
    out.flush();
  };
  return r;
}

}  // namespace herdlab::server
