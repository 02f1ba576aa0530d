// class: to be written.
