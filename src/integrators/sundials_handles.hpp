#pragma once
// RAII owners of every SUNDIALS handle statlin uses. This is the only file
// that calls a SUNDIALS *Free / *Destroy function. Declare owners in creation
// order (context first): members are destroyed in reverse, which is the order
// SUNDIALS requires. Also the two pieces of glue that CVODES and KINSOL share:
// the error handler and the copy of a malloc'ed flag name.
#include <cvodes/cvodes.h>
#include <kinsol/kinsol.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>

namespace statlin::sundials {

class Context {
 public:
  Context() {
    if (SUNContext_Create(nullptr, &ctx_) != 0)
      throw std::runtime_error("SUNContext_Create failed");
  }
  ~Context() { SUNContext_Free(&ctx_); }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  operator SUNContext() const { return ctx_; }

 private:
  SUNContext ctx_ = nullptr;
};

struct VectorDeleter {
  void operator()(N_Vector v) const { N_VDestroy(v); }
};
using Vector = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDeleter>;

inline Vector make_vector(sunindextype n, SUNContext ctx) {
  Vector v(N_VNew_Serial(n, ctx));
  if (!v) throw std::runtime_error("N_VNew_Serial failed");
  N_VConst(0.0, v.get());
  return v;
}

class VectorArray {
 public:
  VectorArray() = default;
  VectorArray(int count, N_Vector like) : count_(count) {
    if (count > 0) {
      v_ = N_VCloneVectorArray(count, like);
      if (v_ == nullptr) throw std::runtime_error("N_VCloneVectorArray failed");
    }
  }
  ~VectorArray() {
    if (v_ != nullptr) N_VDestroyVectorArray(v_, count_);
  }
  VectorArray(const VectorArray&) = delete;
  VectorArray& operator=(const VectorArray&) = delete;
  VectorArray(VectorArray&& o) noexcept : v_(o.v_), count_(o.count_) { o.v_ = nullptr; }
  VectorArray& operator=(VectorArray&& o) noexcept {
    std::swap(v_, o.v_);
    std::swap(count_, o.count_);
    return *this;
  }
  N_Vector* get() const { return v_; }
  N_Vector operator[](int i) const { return v_[i]; }
  int size() const { return count_; }

 private:
  N_Vector* v_ = nullptr;
  int count_ = 0;
};

struct MatrixDeleter {
  void operator()(SUNMatrix A) const { SUNMatDestroy(A); }
};
using Matrix = std::unique_ptr<std::remove_pointer_t<SUNMatrix>, MatrixDeleter>;

struct LinearSolverDeleter {
  void operator()(SUNLinearSolver LS) const { SUNLinSolFree(LS); }
};
using LinearSolver = std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, LinearSolverDeleter>;

// CVODES or KINSOL memory.
class CvodeMemory {
 public:
  explicit CvodeMemory(void* mem) : mem_(mem) {
    if (mem_ == nullptr) throw std::runtime_error("CVodeCreate failed");
  }
  ~CvodeMemory() { CVodeFree(&mem_); }
  CvodeMemory(const CvodeMemory&) = delete;
  CvodeMemory& operator=(const CvodeMemory&) = delete;
  void* get() const { return mem_; }

 private:
  void* mem_;
};

class KinsolMemory {
 public:
  explicit KinsolMemory(void* mem) : mem_(mem) {
    if (mem_ == nullptr) throw std::runtime_error("KINCreate failed");
  }
  ~KinsolMemory() { KINFree(&mem_); }
  KinsolMemory(const KinsolMemory&) = delete;
  KinsolMemory& operator=(const KinsolMemory&) = delete;
  void* get() const { return mem_; }

 private:
  void* mem_;
};

// A CVODES or KINSOL error handler (CVErrHandlerFn, KINErrHandlerFn): stores
// "module/function: message" in the std::string that `message` points to,
// registered as the handler's own data (not the callbacks' user data).
inline void record_message(int, const char* module, const char* function, char* msg,
                           void* message) {
  if (message != nullptr)
    *static_cast<std::string*>(message) = std::string(module) + "/" + function + ": " + msg;
}

// The text of a *GetReturnFlagName result, which SUNDIALS malloc's and the
// caller frees; `fallback` where SUNDIALS returns none.
inline std::string take_flag_name(char* name, const std::string& fallback) {
  std::string out = name != nullptr ? name : fallback;
  std::free(name);
  return out;
}

}  // namespace statlin::sundials
