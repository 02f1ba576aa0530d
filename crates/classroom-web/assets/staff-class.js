// staff-class: to be written.
