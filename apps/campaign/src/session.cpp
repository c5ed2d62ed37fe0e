// MPI only when mpirun started the process: a plain `kestrel ...` never initializes MPI, so the
// threaded path has no MPI start-up cost and works where no MPI runtime is installed.
#include <cstdlib>

#include "kestrel/campaign/campaign.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

#ifdef KESTREL_WITH_MPI
// Every MPI call here and in mpi_runner.cpp goes through the PMPI_ names: Ipopt's sequential
// MUMPS (libdmumps_seq) exports dummy MPI_Init, MPI_Comm_rank and MPI_Finalize of its own, and
// wins the MPI_ names when it is loaded before libmpi (rank 0 of 1 on every rank).
#include <mpi.h>
#endif

// OpenBLAS (the BLAS Kestrel builds with, cmake/KestrelDependencies.cmake).
extern "C" void openblas_set_num_threads(int threads);

namespace kestrel::campaign {

namespace {

// The launcher's environment (Open MPI's, or a PMI/PMIx launcher such as Slurm's srun).
const char* launcher_size() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "PMI_SIZE"})
    if (const char* value = std::getenv(name)) return value;
  return nullptr;
}

}  // namespace

bool built_with_mpi() {
#ifdef KESTREL_WITH_MPI
  return true;
#else
  return false;
#endif
}

Session::Session() {
  // A campaign is parallel across runs: BLAS threads inside a run would only oversubscribe the
  // cores (threads x BLAS threads, or ranks x BLAS threads).
  openblas_set_num_threads(1);
  const char* size = launcher_size();
  if (!size && !std::getenv("PMIX_RANK")) return;
#ifdef KESTREL_WITH_MPI
  int provided = 0;
  PMPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  PMPI_Comm_size(MPI_COMM_WORLD, &size_);
  mpi_ = true;
#else
  if (size && std::atoi(size) > 1)
    throw InvalidInput(
        "mpirun: this kestrel was built without MPI (KESTREL_WITH_MPI=OFF); run it without "
        "mpirun for the threaded campaign");
#endif
}

Session::~Session() {
#ifdef KESTREL_WITH_MPI
  if (mpi_) PMPI_Finalize();
#endif
}

}  // namespace kestrel::campaign
