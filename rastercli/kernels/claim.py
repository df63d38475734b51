"""Work that threads share by claiming it: every thread's kernel takes the next item of one list
until none is left, so a thread that starts late or is slowed by the machine takes less, and no
thread waits for another at the end of a stage while work is left."""

from numba import types
from numba.extending import intrinsic


@intrinsic
def claim(typingctx, taken):
    """taken[0] += 1 as one atomic step, returning the value before: the index of the item this
    call takes. taken is a (1,) int64 array that the threads of one stage share, zero at its
    start."""
    if not (isinstance(taken, types.Array) and taken.dtype == types.int64):
        return None

    def codegen(context, builder, signature, args):
        array = context.make_array(signature.args[0])(context, builder, args[0])
        one = context.get_constant(types.int64, 1)
        # Monotonic is enough: what the items write is published by the join of the threads.
        return builder.atomic_rmw("add", array.data, one, "monotonic")

    return types.int64(taken), codegen
