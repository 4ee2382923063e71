"""Examples of your own code for rmp: a user field (maze_follower). Installed with rmp, so
``field._target_=rmp.examples.maze_follower.corridors`` works from any folder."""
