// Redaction of secrets however they are written (base/redact.h).
#include "base/redact.h"

#include <gtest/gtest.h>

#include "base/json.h"

namespace agnav {
namespace {

TEST(RedactTest, ARegisteredKeyIsFoundPlainAndJsonEscaped) {
  const std::string key = "unit-REDACT/key+0123456789";
  RegisterSecret(key);
  EXPECT_EQ(Redact("x " + key + " y"), "x [redacted] y");
  // \/ and \uXXXX, as a proxy that escapes the header it echoes writes them.
  const std::string escaped = R"(\u0075nit-REDACT\/key\u002b0123456789)";
  const std::string out = Redact(R"({"message":"saw )" + escaped + R"( here"})");
  EXPECT_EQ(out, R"({"message":"saw [redacted] here"})");
  // The escapes elsewhere are left as they were.
  EXPECT_EQ(Redact(R"(a\/b \u00e9)"), R"(a\/b \u00e9)");
}

TEST(RedactTest, CredentialShapesAreFoundEscapedToo) {
  const std::string tail = "ABCDEFGHIJKLMNOPQRSTUVWX";
  EXPECT_EQ(Redact("key sk-" + tail), "key sk-[redacted]");
  EXPECT_EQ(Redact(R"(key \u0073k-)" + tail), R"(key \u0073k-[redacted])");
  EXPECT_EQ(Redact(R"(Authorization: \u0042earer abc.def)"),
            R"(Authorization: \u0042earer [redacted])");
}

TEST(RedactTest, UrlCredentialsAreSecrets) {
  EXPECT_EQ(Redact("POST https://me:pa55word@host:8080/v1/chat/completions?key=AbC123&alt=json"),
            "POST https://[redacted]@host:8080/v1/chat/completions?key=[redacted]&alt=json");
  EXPECT_EQ(Redact("https://host/v1?api-version=2024-02-01&access_token=t0k3n"),
            "https://host/v1?api-version=2024-02-01&access_token=[redacted]");
  EXPECT_EQ(Redact("http://127.0.0.1:9000/v1 and user@example.org"),
            "http://127.0.0.1:9000/v1 and user@example.org");
}

TEST(RedactTest, RedactStringsReachesEveryDecodedString) {
  const std::string key = "unit-STRINGS-0123456789";
  RegisterSecret(key);
  Json j = Json::parse(R"({"content": "\u0075nit-STRINGS-0123456789",
                           "calls": [{"arguments": "{\"k\": \"unit-STRINGS-0123456789\"}"}],
                           "unit-STRINGS-0123456789": 1, "n": 5})");
  RedactStrings(&j);
  const std::string dumped = j.dump();
  EXPECT_EQ(dumped.find("STRINGS"), std::string::npos) << dumped;
  EXPECT_EQ(j["content"], "[redacted]");
  EXPECT_EQ(j["n"], 5);
}

}  // namespace
}  // namespace agnav
