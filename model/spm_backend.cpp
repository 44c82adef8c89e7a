// libruss_spm.so: SpmBackend over Debian's libsentencepiece (see spm_backend.h for why this is a separate module).
#include "model/spm_backend.h"

#include <dlfcn.h>
#include <sentencepiece_processor.h>
#include <sentencepiece_trainer.h>

#include <mutex>
#include <new>
#include <ostream>

namespace russ::model {
namespace {

class VectorIterator : public sentencepiece::SentenceIterator {
 public:
  explicit VectorIterator(const std::vector<std::string>& v) : v_(v) {}
  bool done() const override { return i_ >= v_.size(); }
  void Next() override { ++i_; }
  const std::string& value() const override { return v_[i_]; }
  sentencepiece::util::Status status() const override { return sentencepiece::util::Status(); }

 private:
  const std::vector<std::string>& v_;
  size_t i_ = 0;
};

class SentencePieceBackend final : public SpmBackend {
 public:
  bool train(const std::string& args, const std::vector<std::string>& corpus, std::string* proto,
             std::string* err) override {
    VectorIterator it(corpus);
    const auto s = sentencepiece::SentencePieceTrainer::Train(args, &it, proto);
    if (!s.ok()) *err = s.ToString();
    return s.ok();
  }
  bool load(const std::string& proto, std::string* err) override {
    const auto s = sp_.LoadFromSerializedProto(proto);
    if (!s.ok()) *err = s.ToString();
    return s.ok();
  }
  bool encode(const std::string& text, std::vector<int>* ids, std::string* err) const override {
    const auto s = sp_.Encode(text, ids);
    if (!s.ok()) *err = s.ToString();
    return s.ok();
  }
  bool encode_pieces(const std::string& text, std::vector<std::string>* pieces, std::string* err) const override {
    const auto s = sp_.Encode(text, pieces);
    if (!s.ok()) *err = s.ToString();
    return s.ok();
  }
  bool decode(const std::vector<int>& ids, std::string* text, std::string* err) const override {
    const auto s = sp_.Decode(ids, text);
    if (!s.ok()) *err = s.ToString();
    return s.ok();
  }
  std::string serialized() const override { return sp_.serialized_model_proto(); }
  int piece_size() const override { return sp_.GetPieceSize(); }
  std::string id_to_piece(int id) const override { return sp_.IdToPiece(id); }
  int piece_to_id(const std::string& piece) const override { return sp_.PieceToId(piece); }
  bool is_control(int id) const override { return sp_.IsControl(id); }
  bool is_unknown(int id) const override { return sp_.IsUnknown(id); }
  bool is_unused(int id) const override { return sp_.IsUnused(id); }
  bool is_byte(int id) const override { return sp_.IsByte(id); }
  int bos_id() const override { return sp_.bos_id(); }
  int eos_id() const override { return sp_.eos_id(); }
  int pad_id() const override { return sp_.pad_id(); }
  int unk_id() const override { return sp_.unk_id(); }

 private:
  sentencepiece::SentencePieceProcessor sp_;
};

// Under RTLD_DEEPBIND this module binds std::cout/cerr/clog to libstdc++'s own storage, but a program that uses
// them holds copy-relocated instances, so libstdc++ initialised those and left its own storage raw (SentencePiece's
// logging then crashes). Construct the raw ones as streams sharing the program's buffers.
void rebind_standard_streams() {
  void* libstdcxx = ::dlopen("libstdc++.so.6", RTLD_NOW | RTLD_NOLOAD);
  void* program = ::dlopen(nullptr, RTLD_NOW);  // (RTLD_DEFAULT would search this module's deep scope first)
  if (!libstdcxx || !program) return;
  for (const char* name : {"_ZSt4cout", "_ZSt4cerr", "_ZSt4clog"}) {
    void* own = ::dlsym(libstdcxx, name);
    void* used = ::dlsym(program, name);
    if (own && used && own != used) new (own) std::ostream(static_cast<std::ostream*>(used)->rdbuf());
  }
}

}  // namespace
}  // namespace russ::model

extern "C" __attribute__((visibility("default"))) russ::model::SpmBackend* russ_spm_backend_new() {
  static std::once_flag once;
  std::call_once(once, russ::model::rebind_standard_streams);
  return new russ::model::SentencePieceBackend();
}
