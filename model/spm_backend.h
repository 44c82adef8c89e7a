// SpmBackend: the SentencePiece calls russ uses, behind a virtual interface implemented in the separately loaded
// module libruss_spm.so (spm_backend.cpp). Why a module: Debian's libsentencepiece bundles protobuf-lite 3.14 and
// exports its symbols, while libtorch loads the system libprotobuf 3.21; linked into one binary they interpose and
// crash at start-up. tokenizer.cpp dlopen()s the module with RTLD_LOCAL | RTLD_DEEPBIND so each copy binds to its
// own protobuf. Only virtual calls and std types cross the boundary; no exceptions do.
#pragma once

#include <string>
#include <vector>

namespace russ::model {

class SpmBackend {
 public:
  virtual ~SpmBackend() = default;
  // Trains from memory with SentencePiece flags `args`; returns false with `err` set on failure.
  virtual bool train(const std::string& args, const std::vector<std::string>& corpus, std::string* model_proto,
                     std::string* err) = 0;
  virtual bool load(const std::string& model_proto, std::string* err) = 0;
  virtual bool encode(const std::string& text, std::vector<int>* ids, std::string* err) const = 0;
  virtual bool encode_pieces(const std::string& text, std::vector<std::string>* pieces, std::string* err) const = 0;
  virtual bool decode(const std::vector<int>& ids, std::string* text, std::string* err) const = 0;
  virtual std::string serialized() const = 0;
  virtual int piece_size() const = 0;
  virtual std::string id_to_piece(int id) const = 0;
  virtual int piece_to_id(const std::string& piece) const = 0;
  virtual bool is_control(int id) const = 0;
  virtual bool is_unknown(int id) const = 0;
  virtual bool is_unused(int id) const = 0;
  virtual bool is_byte(int id) const = 0;
  virtual int bos_id() const = 0;
  virtual int eos_id() const = 0;
  virtual int pad_id() const = 0;
  virtual int unk_id() const = 0;
};

}  // namespace russ::model

// Exported by libruss_spm.so.
extern "C" russ::model::SpmBackend* russ_spm_backend_new();
