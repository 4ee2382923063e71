"""What the experiment is made of: the maze, vector fields, references and the rigid body."""
