"""What a design returns: the cart series, a designed manoeuvre, a sequence of them."""
