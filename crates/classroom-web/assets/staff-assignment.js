// staff-assignment: to be written.
