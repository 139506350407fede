#include "base/json_stream.h"

#include <zlib.h>

#include <cstdio>
#include <istream>
#include <memory>
#include <streambuf>
#include <vector>

namespace agnav {
namespace {

// A streambuf over a gzip (or plain) file, counting the bytes it gives out
// and ending early at the cap. It also guards the parser's memory: nlohmann's
// lexer keeps every byte of the token it is reading, whitespace before it
// included, so 600 MB of padding cost a gigabyte. Outside strings, a run of
// whitespace is passed on as at most kKeptWhitespace bytes; a string longer
// than max_token, or a number or literal longer than that, ends the stream.
class InflateBuf : public std::streambuf {
 public:
  InflateBuf(gzFile f, uint64_t max_bytes, uint64_t max_token)
      : f_(f), max_(max_bytes), max_token_(max_token), raw_(1 << 16), out_(1 << 16) {}
  uint64_t served() const { return served_; }
  uint64_t collapsed() const { return collapsed_; }
  bool over_cap() const { return over_; }
  bool read_error() const { return error_; }
  const std::string& refusal() const { return refusal_; }

 protected:
  int_type underflow() override {
    if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
    while (true) {
      if (!refusal_.empty()) return traits_type::eof();
      if (served_ >= max_) {
        over_ = !gzeof(f_) || gzread(f_, raw_.data(), 1) > 0;
        return traits_type::eof();
      }
      const unsigned want = static_cast<unsigned>(std::min<uint64_t>(raw_.size(), max_ - served_));
      const int n = gzread(f_, raw_.data(), want);
      if (n < 0) {
        error_ = true;
        return traits_type::eof();
      }
      if (n == 0) {
        int err = 0;
        gzerror(f_, &err);
        if (err != Z_OK && err != Z_STREAM_END) error_ = true;
        return traits_type::eof();
      }
      served_ += static_cast<uint64_t>(n);
      const size_t kept = Filter(raw_.data(), static_cast<size_t>(n));
      if (kept > 0) {
        setg(out_.data(), out_.data(), out_.data() + kept);
        return traits_type::to_int_type(*gptr());
      }
    }
  }

 private:
  static constexpr uint64_t kKeptWhitespace = 64;

  // Copies raw[0, n) into out_, guarding token sizes; returns the bytes kept.
  size_t Filter(const char* raw, size_t n) {
    size_t k = 0;
    for (size_t i = 0; i < n; ++i) {
      const char c = raw[i];
      if (in_string_) {
        if (++run_ > max_token_) return Refuse("a string longer than");
        if (escape_) {
          escape_ = false;
        } else if (c == '\\') {
          escape_ = true;
        } else if (c == '"') {
          in_string_ = false;
          run_ = 0;
        }
      } else if (c == ' ' || c == '\t' || c == '\n' || c == '\r') {
        run_ = 0;
        if (++spaces_ > kKeptWhitespace) {
          ++collapsed_;
          continue;
        }
      } else {
        spaces_ = 0;
        if (c == '"') {
          in_string_ = true;
          run_ = 0;
        } else if (c == '[' || c == ']' || c == '{' || c == '}' || c == ',' || c == ':') {
          run_ = 0;
        } else if (++run_ > max_token_) {
          return Refuse("a number or literal longer than");
        }
      }
      out_[k++] = c;
    }
    return k;
  }
  size_t Refuse(const char* what) {
    refusal_ = std::string(what) + " " + std::to_string(max_token_ >> 20) + " MB";
    return 0;
  }

  gzFile f_;
  uint64_t max_, max_token_;
  uint64_t served_ = 0, collapsed_ = 0;
  bool over_ = false, error_ = false;
  bool in_string_ = false, escape_ = false;
  uint64_t run_ = 0, spaces_ = 0;
  std::string refusal_;
  std::vector<char> raw_, out_;
};

// Builds values from SAX events; hands them to the visitor at the level it asked.
class Sax {
 public:
  Sax(JsonVisitor* v, int max_depth) : v_(v), max_depth_(max_depth) {}
  const Status& status() const { return status_; }

  bool null() { return Scalar(Json(nullptr)); }
  bool boolean(bool b) { return Scalar(Json(b)); }
  bool number_integer(Json::number_integer_t n) { return Scalar(Json(n)); }
  bool number_unsigned(Json::number_unsigned_t n) { return Scalar(Json(n)); }
  bool number_float(Json::number_float_t d, const std::string&) { return Scalar(Json(d)); }
  bool string(std::string& s) { return Scalar(Json(std::move(s))); }
  bool binary(Json::binary_t&) { return Fail("binary values are not JSON"); }

  bool start_object(std::size_t) { return Open(Json::object()); }
  bool start_array(std::size_t) { return Open(Json::array()); }
  bool end_object() { return Close(); }
  bool end_array() { return Close(); }
  bool key(std::string& k) {
    if (depth_ == 1) {
      top_key_ = k;
      action_ = v_->TopKey(k);
      return true;
    }
    if (depth_ == 2 && action_ == JsonVisitor::Action::kEachItem && item_is_member_) {
      item_ = k;
    }
    if (!stack_.empty()) key_ = std::move(k);
    return true;
  }
  bool parse_error(std::size_t position, const std::string&, const Json::exception& e) {
    std::string m = e.what();
    size_t at = m.find("] ");
    return Fail("invalid JSON at byte " + std::to_string(position) + ": " +
                (at == std::string::npos ? m : m.substr(at + 2)));
  }

 private:
  // Whether the value now starting (at depth_ + 1 once opened) is built.
  bool Building() const {
    if (!stack_.empty()) return true;
    if (depth_ == 1) return action_ == JsonVisitor::Action::kBuild;
    if (depth_ == 2 && action_ == JsonVisitor::Action::kEachItem) return want_;
    return false;
  }
  // Called before a value at the current depth starts: items get their name.
  void BeginValue() {
    if (depth_ == 2 && action_ == JsonVisitor::Action::kEachItem && stack_.empty()) {
      if (!item_is_member_) item_ = std::to_string(index_++);
      want_ = v_->WantItem(top_key_, item_);
    }
  }
  bool Scalar(Json j) {
    if (depth_ == 0) return Fail("the top level is not an object");
    if (depth_ == 1 && action_ == JsonVisitor::Action::kEachItem) {
      return Fail("'" + top_key_ + "' must be a list or an object");
    }
    BeginValue();
    if (!stack_.empty()) {
      Add(std::move(j));
      return true;
    }
    if (!Building()) return true;
    return Deliver(std::move(j));
  }
  bool Open(Json container) {
    if (depth_ == 0) {
      if (!container.is_object()) return Fail("the top level is not an object");
      depth_ = 1;
      return true;
    }
    if (depth_ + 1 > max_depth_) {
      return Fail("nested more than " + std::to_string(max_depth_) + " levels deep");
    }
    if (depth_ == 1 && action_ == JsonVisitor::Action::kEachItem) {
      item_is_member_ = container.is_object();
      index_ = 0;
      ++depth_;
      return true;
    }
    BeginValue();
    const bool build = Building();
    ++depth_;
    if (!stack_.empty()) {
      Add(std::move(container));
      stack_.push_back(stack_.back()->is_array() ? &stack_.back()->back()
                                                 : &(*stack_.back())[last_key_]);
      return true;
    }
    if (build) {
      root_ = std::move(container);
      stack_.push_back(&root_);
    }
    return true;
  }
  bool Close() {
    --depth_;
    if (stack_.empty()) return true;
    stack_.pop_back();
    if (!stack_.empty()) return true;
    return Deliver(std::move(root_));
  }
  void Add(Json j) {
    Json* top = stack_.back();
    if (top->is_array()) {
      top->push_back(std::move(j));
    } else {
      last_key_ = key_;
      (*top)[key_] = std::move(j);
    }
  }
  bool Deliver(Json j) {
    Status s =
        depth_ == 1 ? v_->Value(top_key_, std::move(j)) : v_->Item(top_key_, item_, std::move(j));
    if (!s.ok()) {
      status_ = s;
      return false;
    }
    return true;
  }
  bool Fail(const std::string& what) {
    if (status_.ok()) status_ = Status::InvalidArgument(what);
    return false;
  }

  JsonVisitor* v_;
  int max_depth_;
  int depth_ = 0;
  std::string top_key_, item_, key_, last_key_;
  JsonVisitor::Action action_ = JsonVisitor::Action::kSkip;
  bool item_is_member_ = false, want_ = false;
  size_t index_ = 0;
  Json root_;
  std::vector<Json*> stack_;
  Status status_;
};

struct GzCloser {
  void operator()(gzFile f) const { gzclose(f); }
};

}  // namespace

Status StreamJsonFile(const std::string& path, JsonVisitor* visitor, const JsonStreamOptions& o) {
  FILE* probe = std::fopen(path.c_str(), "rb");
  if (probe == nullptr) return Status::NotFound(path + ": cannot open");
  unsigned char magic[2] = {0, 0};
  const size_t got = std::fread(magic, 1, 2, probe);
  std::fclose(probe);
  const bool gzip = got == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
  if (!gzip && !o.allow_plain) return Status::InvalidArgument(path + ": not a gzip file");
  std::unique_ptr<gzFile_s, GzCloser> f(gzopen(path.c_str(), "rb"));
  if (!f) return Status::IoError(path + ": cannot open");
  gzbuffer(f.get(), 1 << 17);
  InflateBuf buf(f.get(), o.max_bytes, o.max_token_bytes);
  std::istream in(&buf);
  Sax sax(visitor, o.max_depth);
  bool ok = false;
  try {
    ok = Json::sax_parse(in, &sax);
  } catch (const std::exception& e) {
    return Status::InvalidArgument(path + ": " + e.what());
  }
  if (!buf.refusal().empty()) {
    return Status::InvalidArgument(path + ": holds " + buf.refusal() + " after " +
                                   std::to_string(buf.served()) + " bytes; refused");
  }
  if (buf.over_cap()) {
    return Status::InvalidArgument(path + ": inflates to more than " +
                                   std::to_string(o.max_bytes >> 20) + " MB; refused (" +
                                   o.max_bytes_flag + " raises the cap)");
  }
  if (buf.read_error()) {
    int err = 0;
    const char* m = gzerror(f.get(), &err);
    const std::string what = m ? m : "";
    if (what.find("unexpected end of file") != std::string::npos) {
      return Status::Corruption(path + ": truncated gzip stream (unexpected end of file after " +
                                std::to_string(buf.served()) + " decompressed bytes)");
    }
    return Status::Corruption(path + ": damaged gzip stream after " + std::to_string(buf.served()) +
                              " decompressed bytes (" + what + ")");
  }
  if (!ok || !sax.status().ok()) {
    if (!sax.status().ok() && sax.status().code() != Status::Code::kInvalidArgument) {
      return sax.status();
    }
    return Status::InvalidArgument(path + ": " +
                                   (sax.status().ok() ? "invalid JSON" : sax.status().message()));
  }
  return Status::Ok();
}

}  // namespace agnav
