pub mod axis_sim;
