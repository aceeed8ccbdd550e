// The program built without MPI: one process.
#include "cli/process_session.hpp"

namespace statlin::cli {

struct ProcessSession::MpiState {};

ProcessSession::ProcessSession(int&, char**&) {}
ProcessSession::~ProcessSession() = default;

}  // namespace statlin::cli
