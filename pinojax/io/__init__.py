"""Everything that touches the disk: checkpoints of the evolving state in a run folder."""

from pinojax.io.checkpoint import (
    CHECKPOINTS_FOLDER,
    CheckpointError,
    Checkpointer,
    restore_checkpoint,
    save_checkpoint,
)

__all__ = [
    "CHECKPOINTS_FOLDER",
    "CheckpointError",
    "Checkpointer",
    "restore_checkpoint",
    "save_checkpoint",
]
