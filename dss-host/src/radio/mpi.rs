//! The ranks of an MPI job as a [`Group`] (cargo feature `mpi`; Open MPI through the `mpi`
//! crate): `dss run --mpi` under `mpirun` or `srun` (docs/mpi.md).

use super::ranks::Group;
use mpi::datatype::PartitionMut;
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::{Communicator, CommunicatorCollectives};
use mpi::Threading;
use std::sync::atomic::{AtomicU64, Ordering};

/// The job's world communicator, MPI initialised for calls from any thread; MPI is finalised
/// when it is dropped.
pub struct MpiGroup {
    world: SimpleCommunicator,
    /// Kept for its drop (`MPI_Finalize`), after the communicator's.
    _universe: Universe,
    /// Gathers done and the bytes this rank contributed to them.
    gathers: AtomicU64,
    bytes_out: AtomicU64,
}

// SAFETY: `MpiGroup::init` refuses an MPI library that does not grant MPI_THREAD_MULTIPLE, under
// which MPI may be called from any thread, concurrently; the communicator is only a handle that
// MPI keeps valid until finalisation (the group's drop).
unsafe impl Sync for MpiGroup {}
// SAFETY: as for `Sync`: with MPI_THREAD_MULTIPLE the handle may be used from any thread.
unsafe impl Send for MpiGroup {}

impl MpiGroup {
    /// Initialises MPI (once per process) and takes its world.
    pub fn init() -> Result<Self, String> {
        let (universe, threading) = mpi::initialize_with_threading(Threading::Multiple)
            .ok_or("MPI is already initialised in this process")?;
        if threading != Threading::Multiple {
            return Err(format!(
                "the MPI library grants {threading:?} threading; dss needs Multiple (its run \
                 calls MPI from a worker thread)"
            ));
        }
        Ok(MpiGroup {
            world: universe.world(),
            _universe: universe,
            gathers: AtomicU64::new(0),
            bytes_out: AtomicU64::new(0),
        })
    }

    /// Gathers so far and the bytes this rank contributed to them.
    pub fn traffic(&self) -> (u64, u64) {
        (
            self.gathers.load(Ordering::Relaxed),
            self.bytes_out.load(Ordering::Relaxed),
        )
    }

    /// The processor this rank runs on (`MPI_Get_processor_name`).
    pub fn processor(&self) -> String {
        mpi::environment::processor_name().unwrap_or_default()
    }

    /// Every rank's `value`, in rank order (collective).
    pub fn all_gather_u64(&self, value: u64) -> Vec<u64> {
        let mut all = vec![0u64; self.size()];
        self.world.all_gather_into(&value, &mut all[..]);
        all
    }
}

impl Group for MpiGroup {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn all_gather(&self, bytes: &[u8]) -> Vec<Vec<u8>> {
        let size = self.size();
        let n = i32::try_from(bytes.len()).expect("under 2 GiB per rank and exchange");
        let mut counts = vec![0i32; size];
        self.world.all_gather_into(&n, &mut counts[..]);
        let mut displs = Vec::with_capacity(size);
        let mut total = 0usize;
        for &c in &counts {
            displs.push(i32::try_from(total).expect("under 2 GiB per exchange"));
            total += c as usize;
        }
        let mut buf = vec![0u8; total];
        // Nothing to swap (every rank knows it from the counts): no call, whose empty send and
        // receive buffers would share one dangling address, which MPI refuses as aliased.
        if total > 0 {
            let mut parts = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
            self.world.all_gather_varcount_into(bytes, &mut parts);
        }
        self.gathers.fetch_add(1, Ordering::Relaxed);
        self.bytes_out
            .fetch_add(bytes.len() as u64, Ordering::Relaxed);
        let mut out = Vec::with_capacity(size);
        let mut at = 0;
        for &c in &counts {
            out.push(buf[at..at + c as usize].to_vec());
            at += c as usize;
        }
        out
    }
}
